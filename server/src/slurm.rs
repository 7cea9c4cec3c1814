//! The Slurm executor (`--executor slurm`): each claimed job runs as an `sbatch` of `grainflow run` into the shared results directory, tracked with `squeue`/`sacct`, cancelled with `scancel`, its outcome mapped onto the job table's states and retry rules.
//!
//! The job table stays the source of truth: the Slurm job id is stored with the attempt
//! (`submitting` while `sbatch` runs, found again by job name), the worker renews the
//! attempt's lease while it tracks the job, and a worker that stops leaves the job
//! `running`; the next Slurm worker adopts it (`Store::adopt_slurm_job`) instead of the
//! sweeper re-queuing it, so a restart loses nothing and never runs a job twice.

use crate::state::AppState;
use crate::store::{JobRow, Outcome};
use crate::time::now_ms;
use crate::worker::{append_log, attempt_dir, discard_attempt, failure, finish, job_dir, progress_of};
use grainflow_api::live::LiveReader;
use grainflow_api::{JobProgress, JobState, StreamProgress};
use grainflow_solver::output::manifest::{Manifest, RunStatus};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::process::Command;

/// How long one Slurm command may take.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(30);

/// The Slurm job name of a grainflow job (how a worker finds a job `sbatch` answered for
/// after the worker died).
pub fn slurm_name(id: &str) -> String {
    format!("gf-{id}")
}

/// Where a Slurm job is, as far as grainflow cares.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SlurmState {
    /// Pending, running, completing, suspended, requeued…
    Active(String),
    /// A terminal state (`COMPLETED`, `FAILED`, `TIMEOUT`, …) and the exit code.
    Done { state: String, exit_code: Option<i32> },
    /// Slurm has no record of it (purged, or never submitted).
    Unknown,
}

/// Parses a Slurm state word (`CANCELLED by 0` → `CANCELLED`; `COMPLETED` …).
pub fn classify(state: &str, exit_code: Option<i32>) -> SlurmState {
    let word = state.split_whitespace().next().unwrap_or("").trim_end_matches('+').to_ascii_uppercase();
    match word.as_str() {
        "COMPLETED" | "FAILED" | "TIMEOUT" | "NODE_FAIL" | "PREEMPTED" | "CANCELLED" | "OUT_OF_MEMORY"
        | "BOOT_FAIL" | "DEADLINE" | "REVOKED" | "SPECIAL_EXIT" => SlurmState::Done { state: word, exit_code },
        "" => SlurmState::Unknown,
        _ => SlurmState::Active(word),
    }
}

/// `0:15` (exit code : signal) → 0.
fn parse_exit(text: &str) -> Option<i32> {
    text.split(':').next()?.trim().parse().ok()
}

async fn command(program: &str, args: &[String]) -> Result<(bool, String, String), String> {
    let output = tokio::time::timeout(COMMAND_TIMEOUT, Command::new(program).args(args).kill_on_drop(true).output())
        .await
        .map_err(|_| format!("{program} did not answer in {COMMAND_TIMEOUT:?}"))?
        .map_err(|e| format!("cannot run {program}: {e}"))?;
    Ok((
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).trim().to_string(),
        String::from_utf8_lossy(&output.stderr).trim().to_string(),
    ))
}

/// The state of a Slurm job: `squeue -t all` (live jobs and those finished within
/// `MinJobAge`), then `sacct` (needs accounting), then `scontrol show job`.
pub async fn query(slurm_id: &str) -> Result<SlurmState, String> {
    let args = ["-h", "-t", "all", "-j", slurm_id, "-o", "%T"].map(String::from);
    if let (true, out, _) = command("squeue", &args).await?
        && let Some(line) = out.lines().next()
        && !line.trim().is_empty()
    {
        let state = classify(line, None);
        if !matches!(state, SlurmState::Done { .. }) {
            return Ok(state);
        }
    }
    let args = ["-n", "-X", "-P", "-j", slurm_id, "-o", "State,ExitCode"].map(String::from);
    if let Ok((true, out, _)) = command("sacct", &args).await
        && let Some(line) = out.lines().next()
        && let Some((state, exit)) = line.split_once('|')
    {
        return Ok(classify(state, parse_exit(exit)));
    }
    let args = ["show", "job", "-o", slurm_id].map(String::from);
    match command("scontrol", &args).await? {
        (true, out, _) => {
            let field = |key: &str| {
                out.split_whitespace().find_map(|kv| kv.strip_prefix(key)).map(str::to_string).unwrap_or_default()
            };
            Ok(classify(&field("JobState="), parse_exit(&field("ExitCode="))))
        }
        (false, _, err) if err.contains("Invalid job id") => Ok(SlurmState::Unknown),
        (false, _, err) => Err(format!("scontrol show job {slurm_id}: {err}")),
    }
}

/// What to do with the job once its Slurm job has ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// A terminal job state with this error message (none for success).
    Finish { state: JobState, error: Option<String> },
    /// Back to the queue: `counted` false gives the attempt back (preemption); the
    /// attempt's history outcome is `outcome`.
    Retry { outcome: &'static str, counted: bool, why: String },
}

/// Maps a finished Slurm job onto the job table. `manifest` is the run's status and
/// message if it wrote one; `cancel_requested` says grainflow itself ran `scancel`.
pub fn decide(slurm: &SlurmState, manifest: Option<(RunStatus, String)>, cancel_requested: bool) -> Decision {
    let finish = |state, error: Option<String>| Decision::Finish { state, error };
    if cancel_requested {
        return finish(JobState::Cancelled, Some("cancelled (scancel)".to_string()));
    }
    let retry = |outcome, why: String| Decision::Retry { outcome, counted: true, why };
    // A manifest is the solver's own verdict, whatever happened after it was written (or
    // whether Slurm still remembers the job): a tripped guard fails the job (no retry, as
    // for a local run).
    match &manifest {
        Some((RunStatus::Succeeded, _)) => return finish(JobState::Succeeded, None),
        Some((RunStatus::Failed, message)) => return finish(JobState::Failed, Some(message.clone())),
        _ => {}
    }
    let (state, exit_code) = match slurm {
        SlurmState::Done { state, exit_code } => (state.as_str(), *exit_code),
        SlurmState::Active(_) => unreachable!("decide is called for finished Slurm jobs"),
        SlurmState::Unknown => return retry("lost", "Slurm has no record of the job".to_string()),
    };
    let code = exit_code.map_or_else(String::new, |c| format!(", exit code {c}"));
    match (state, manifest) {
        ("TIMEOUT", _) => finish(
            JobState::Failed,
            Some("the Slurm job hit its time limit (raise --slurm-time-margin or --slurm-time-minutes)".to_string()),
        ),
        ("OUT_OF_MEMORY", _) => finish(JobState::Failed, Some("the Slurm job ran out of memory".to_string())),
        ("DEADLINE", _) => finish(JobState::Failed, Some("the Slurm job passed its deadline".to_string())),
        ("PREEMPTED", _) => {
            Decision::Retry { outcome: "preempted", counted: false, why: "the Slurm job was preempted".to_string() }
        }
        ("NODE_FAIL" | "BOOT_FAIL", _) => retry("node_failure", format!("the Slurm job's node failed ({state})")),
        ("CANCELLED", _) => retry("killed", "the Slurm job was cancelled outside grainflow".to_string()),
        (_, Some(_)) => retry("killed", format!("the run was stopped by a signal (Slurm state {state}{code})")),
        (_, None) => retry("failed", format!("the Slurm job ended {state}{code} without writing a manifest")),
    }
}

/// Quotes `s` for `sh`.
fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// The `grainflow` CLI the batch script runs.
fn grainflow_binary(state: &AppState) -> PathBuf {
    if let Some(path) = &state.config.slurm_grainflow {
        return path.clone();
    }
    let beside = std::env::current_exe().ok().and_then(|exe| exe.parent().map(|d| d.join("grainflow")));
    match beside {
        Some(path) if path.is_file() => path,
        _ => PathBuf::from("grainflow"),
    }
}

/// The batch script of one attempt.
pub fn batch_script(grainflow: &Path, scene: &Path, out: &Path, live: &Path, threads: usize, frame_ms: u64) -> String {
    format!(
        "#!/bin/sh\n# grainflow job (written by grainflow-server --executor slurm)\nexec {} run {} --out {} --threads {threads} --live {} --frame-interval-ms {frame_ms}\n",
        sh_quote(&grainflow.display().to_string()),
        sh_quote(&scene.display().to_string()),
        sh_quote(&out.display().to_string()),
        sh_quote(&live.display().to_string()),
    )
}

/// The time limit in minutes: `--slurm-time-minutes`, else the predicted wall time (the
/// job's particle-steps over a short calibration run's throughput on this host) times the
/// margin, at least `--slurm-min-minutes`.
async fn time_limit_minutes(state: &AppState, job: &JobRow) -> u64 {
    let config = &state.config;
    if let Some(minutes) = config.slurm_time_minutes {
        return minutes.max(1);
    }
    let Ok(scene) = serde_json::from_str::<grainflow_solver::scene::Scene>(&job.scene_json) else {
        return config.slurm_min_minutes.max(1);
    };
    let threads = config.solver_threads.max(1);
    let throughput = tokio::task::spawn_blocking(move || {
        let throughput = grainflow_solver::estimate::calibrate(&scene, Some(threads), 20);
        let steps = grainflow_solver::estimate::estimate(&scene, None).particle_steps;
        (throughput, steps)
    })
    .await;
    let predicted_s = match throughput {
        Ok((t, steps)) if t > 0.0 => steps as f64 / t,
        _ => 0.0,
    };
    time_limit_from(predicted_s, config.slurm_time_margin, config.slurm_min_minutes)
}

/// `predicted_s × margin` in whole minutes, at least `min_minutes` (and 1).
pub fn time_limit_from(predicted_s: f64, margin: f64, min_minutes: u64) -> u64 {
    let minutes = (predicted_s * margin.max(1.0) / 60.0).ceil();
    let minutes = if minutes.is_finite() { minutes.min(1e6) as u64 } else { 0 };
    minutes.max(min_minutes).max(1)
}

/// Runs a claimed job as a Slurm batch job and tracks it to its end.
pub async fn run_job(state: &AppState, job: JobRow, token: String) {
    let id = job.id.clone();
    // The run writes into the attempt's own directory; `finish` publishes it (worker.rs).
    let out_dir = attempt_dir(state, &id, &token);
    let slurm_dir = state.config.slurm_dir(&id);
    let live_dir = state.config.live_dir(&id);
    state.hub.notify_state(&id, JobState::Running);
    let attempt = job.attempts;
    let scene_path = slurm_dir.join(format!("scene-{attempt}.json"));
    let script_path = slurm_dir.join(format!("job-{attempt}.sh"));
    let script = batch_script(
        &grainflow_binary(state),
        &scene_path,
        &out_dir,
        &live_dir,
        state.config.solver_threads.max(1),
        state.config.frame_interval_ms,
    );
    let (prepare_out, prepare_live, scene_json) = (out_dir.clone(), live_dir.clone(), job.scene_json.clone());
    let (prepare_scene, prepare_script, prepare_slurm) = (scene_path.clone(), script_path.clone(), slurm_dir.clone());
    let prepared = tokio::task::spawn_blocking(move || -> std::io::Result<()> {
        std::fs::create_dir_all(&prepare_out)?;
        crate::worker::clear_live(&prepare_live);
        std::fs::create_dir_all(&prepare_live)?;
        std::fs::create_dir_all(&prepare_slurm)?;
        std::fs::write(&prepare_scene, scene_json)?;
        std::fs::write(&prepare_script, script)
    })
    .await
    .unwrap_or_else(|e| Err(std::io::Error::other(e)));
    if let Err(e) = prepared {
        finish(state, &id, &token, failure(format!("cannot prepare the Slurm job's files: {e}")), false).await;
        return;
    }
    if !matches!(state.store.set_result_dir(&id, &token, &job_dir(state, &id).display().to_string()).await, Ok(true))
        || !matches!(state.store.set_slurm_job_id(&id, &token, "submitting").await, Ok(true))
    {
        tracing::warn!(job = %id, "lease lost before sbatch");
        return;
    }
    let minutes = time_limit_minutes(state, &job).await;
    let mut args = vec![
        "--parsable".to_string(),
        format!("--job-name={}", slurm_name(&id)),
        format!("--output={}", slurm_dir.join(format!("slurm-{attempt}-%j.out")).display()),
        format!("--chdir={}", slurm_dir.display()),
        format!("--time={minutes}"),
        "--ntasks=1".to_string(),
        format!("--cpus-per-task={}", state.config.solver_threads.max(1)),
        // grainflow's job table decides about retries, not Slurm.
        "--no-requeue".to_string(),
    ];
    if let Some(partition) = &state.config.slurm_partition {
        args.push(format!("--partition={partition}"));
    }
    if let Some(account) = &state.config.slurm_account {
        args.push(format!("--account={account}"));
    }
    args.extend(state.config.slurm_sbatch_args.iter().filter(|a| !a.is_empty()).cloned());
    args.push(script_path.display().to_string());
    let slurm_id = match command("sbatch", &args).await {
        Ok((true, out, _)) => out.lines().last().unwrap_or("").split(';').next().unwrap_or("").trim().to_string(),
        Ok((false, _, err)) => {
            apply(
                state,
                &job,
                &token,
                Decision::Retry { outcome: "failed", counted: true, why: format!("sbatch refused the job: {err}") },
                None,
            )
            .await;
            return;
        }
        Err(e) => {
            apply(state, &job, &token, Decision::Retry { outcome: "failed", counted: true, why: e }, None).await;
            return;
        }
    };
    if slurm_id.is_empty() || !state.store.set_slurm_job_id(&id, &token, &slurm_id).await.unwrap_or(false) {
        tracing::warn!(job = %id, slurm = %slurm_id, "lease lost after sbatch; cancelling the Slurm job");
        let _ = command("scancel", &[slurm_id]).await;
        return;
    }
    append_log(
        &out_dir,
        &format!(
            "attempt {attempt} submitted by worker {} as Slurm job {slurm_id} ({minutes} min, {} CPUs)",
            job.worker.as_deref().unwrap_or("?"),
            state.config.solver_threads.max(1)
        ),
    );
    tracing::info!(job = %id, slurm = %slurm_id, minutes, "submitted to Slurm");
    track(state, &job, &token, &slurm_id).await;
}

/// Takes over a Slurm job whose worker stopped (see [`crate::store::Store::adopt_slurm_job`]).
pub async fn adopt(state: &AppState, job: JobRow, worker: &str) {
    let id = job.id.clone();
    let Some(token) = job.lease_token.clone() else { return };
    let recorded = state.store.slurm_job_id(&id).await.ok().flatten().unwrap_or_default();
    let slurm_id = if recorded == "submitting" {
        // The worker died while sbatch ran: the job name says whether it was submitted.
        let args = ["-h", "-t", "all", "--name", &slurm_name(&id), "-o", "%i"].map(String::from);
        match command("squeue", &args).await {
            Ok((true, out, _)) if !out.trim().is_empty() => out.lines().last().unwrap_or("").trim().to_string(),
            _ => {
                let why = "the worker stopped before sbatch answered and Slurm has no such job".to_string();
                apply(state, &job, &token, Decision::Retry { outcome: "lost", counted: true, why }, None).await;
                return;
            }
        }
    } else {
        recorded
    };
    if !state.store.set_slurm_job_id(&id, &token, &slurm_id).await.unwrap_or(false) {
        return;
    }
    append_log(&attempt_dir(state, &id, &token), &format!("worker {worker} took over Slurm job {slurm_id}"));
    track(state, &job, &token, &slurm_id).await;
}

/// Follows a submitted Slurm job: renews the lease with its progress (read from its live
/// files), `scancel`s it once the job is `cancelling`, and applies its outcome.
async fn track(state: &AppState, job: &JobRow, token: &str, slurm_id: &str) {
    let id = job.id.clone();
    let channel = state.hub.channel(&id);
    let mut reader = LiveReader::new(&state.config.live_dir(&id));
    let mut last: Option<StreamProgress> = None;
    let mut cancel_requested = false;
    let poll = Duration::from_millis(state.config.slurm_poll_ms.max(50));
    let mut shutdown = state.shutdown.subscribe();
    let mut errors = 0u32;
    let ended = loop {
        if let Some(p) = reader.progress() {
            channel.progress.send_replace(Some(p.clone()));
            last = Some(p);
        }
        let lease_end = now_ms() + state.config.lease_ms as i64;
        match state.store.heartbeat(&id, token, lease_end, last.clone().map(progress_of)).await {
            Ok(Some(JobState::Cancelling)) if !cancel_requested => {
                cancel_requested = true;
                match command("scancel", &[slurm_id.to_string()]).await {
                    Ok((true, _, _)) => {
                        append_log(&attempt_dir(state, &id, token), &format!("scancel {slurm_id} (cancelled)"))
                    }
                    Ok((false, _, err)) => tracing::warn!(job = %id, "scancel {slurm_id}: {err}"),
                    Err(e) => tracing::warn!(job = %id, "scancel {slurm_id}: {e}"),
                }
            }
            Ok(Some(_)) => {}
            Ok(None) => {
                tracing::warn!(job = %id, slurm = %slurm_id, "lease lost while tracking; another worker has the job");
                return;
            }
            Err(e) => tracing::warn!(job = %id, "heartbeat failed: {e}"),
        }
        match query(slurm_id).await {
            Ok(SlurmState::Active(_)) => errors = 0,
            Ok(done) => break done,
            Err(e) => {
                errors += 1;
                tracing::warn!(job = %id, slurm = %slurm_id, "cannot query Slurm ({errors}): {e}");
            }
        }
        tokio::select! {
            _ = tokio::time::sleep(poll) => {}
            _ = shutdown.changed() => {}
        }
        if state.is_shutting_down() {
            // Leave the job running on the cluster: the next Slurm worker adopts it.
            tracing::info!(job = %id, slurm = %slurm_id, "worker stopping; the Slurm job goes on");
            return;
        }
    };
    let own = attempt_dir(state, &id, token);
    let manifest_path = own.join("manifest.json");
    let manifest = tokio::task::spawn_blocking(move || {
        let text = std::fs::read_to_string(manifest_path).ok()?;
        serde_json::from_str::<Manifest>(&text).ok()
    })
    .await
    .ok()
    .flatten();
    if let Some(p) = reader.progress() {
        last = Some(p);
    }
    let decision = decide(&ended, manifest.as_ref().map(|m| (m.status, m.message.clone())), cancel_requested);
    append_log(&own, &format!("Slurm job {slurm_id} ended: {ended:?} -> {decision:?}"));
    let mut diagnosis = None;
    if let Some(m) = &manifest {
        diagnosis = m.diagnosis.as_ref().and_then(|d| serde_json::to_string(d).ok());
    }
    apply(state, job, token, decision, last.map(progress_of).map(|p| (p, diagnosis))).await;
}

async fn apply(
    state: &AppState,
    job: &JobRow,
    token: &str,
    decision: Decision,
    last: Option<(JobProgress, Option<String>)>,
) {
    let id = &job.id;
    let own = attempt_dir(state, id, token);
    let (progress, diagnosis_json) = last.unwrap_or_default();
    match decision {
        Decision::Finish { state: job_state, error } => {
            let outcome = Outcome { state: job_state, error, diagnosis_json, result_bytes: None, progress };
            append_log(&own, &format!("attempt {} finished: {}", job.attempts, outcome.state));
            finish(state, id, token, outcome, true).await;
        }
        Decision::Retry { outcome, counted, why } => {
            let attempts_left = !counted || job.attempts < job.max_attempts;
            if !attempts_left {
                let message = format!("{why}; the job is out of attempts ({} of {})", job.attempts, job.max_attempts);
                append_log(&own, &format!("attempt {} finished: failed ({message})", job.attempts));
                finish(state, id, token, failure(message), true).await;
                return;
            }
            match state.store.requeue_attempt(id, token, outcome, counted, now_ms()).await {
                Ok(true) => {
                    append_log(&own, &format!("attempt {} {outcome}: {why}; re-queued", job.attempts));
                    // Its log stays for the attempt that publishes; its other files go.
                    let _ = tokio::task::spawn_blocking(move || discard_attempt(&own, false)).await;
                    tracing::warn!(job = %id, "{why}; re-queued");
                    state.hub.notify_state(id, JobState::Queued);
                    state.wake.notify_waiters();
                }
                Ok(false) => tracing::warn!(job = %id, "re-queue refused: lease lost"),
                Err(e) => tracing::warn!(job = %id, "re-queue failed: {e}"),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn done(state: &str) -> SlurmState {
        classify(state, Some(0))
    }

    #[test]
    fn slurm_states_are_classified() {
        assert_eq!(classify("RUNNING", None), SlurmState::Active("RUNNING".into()));
        assert_eq!(classify("PENDING", None), SlurmState::Active("PENDING".into()));
        assert_eq!(
            classify("CANCELLED by 0", Some(0)),
            SlurmState::Done { state: "CANCELLED".into(), exit_code: Some(0) }
        );
        assert_eq!(classify("", None), SlurmState::Unknown);
        assert_eq!(parse_exit("1:0"), Some(1));
    }

    #[test]
    fn outcomes_map_onto_states_and_retries() {
        let ok = Some((RunStatus::Succeeded, "done".to_string()));
        let guard = Some((RunStatus::Failed, "speed guard".to_string()));
        let stopped = Some((RunStatus::Cancelled, "cancelled".to_string()));
        assert_eq!(
            decide(&done("COMPLETED"), ok.clone(), false),
            Decision::Finish { state: JobState::Succeeded, error: None }
        );
        assert_eq!(
            decide(&done("FAILED"), guard, false),
            Decision::Finish { state: JobState::Failed, error: Some("speed guard".into()) }
        );
        assert!(matches!(
            decide(&done("FAILED"), None, false),
            Decision::Retry { outcome: "failed", counted: true, .. }
        ));
        assert!(matches!(decide(&done("TIMEOUT"), None, false), Decision::Finish { state: JobState::Failed, .. }));
        assert!(matches!(
            decide(&done("NODE_FAIL"), None, false),
            Decision::Retry { outcome: "node_failure", counted: true, .. }
        ));
        assert!(matches!(
            decide(&done("PREEMPTED"), stopped.clone(), false),
            Decision::Retry { outcome: "preempted", counted: false, .. }
        ));
        assert!(matches!(
            decide(&done("CANCELLED"), stopped.clone(), false),
            Decision::Retry { outcome: "killed", .. }
        ));
        assert!(matches!(
            decide(&done("CANCELLED"), stopped, true),
            Decision::Finish { state: JobState::Cancelled, .. }
        ));
        assert!(matches!(decide(&SlurmState::Unknown, None, false), Decision::Retry { outcome: "lost", .. }));
        assert_eq!(
            decide(&SlurmState::Unknown, ok, false),
            Decision::Finish { state: JobState::Succeeded, error: None },
            "a finished run whose Slurm record is gone still counts"
        );
    }

    #[test]
    fn time_limit_has_a_margin_and_a_floor() {
        assert_eq!(time_limit_from(600.0, 3.0, 10), 30);
        assert_eq!(time_limit_from(1.0, 3.0, 10), 10);
        assert_eq!(time_limit_from(f64::NAN, 3.0, 5), 5);
    }

    #[test]
    fn batch_script_quotes_paths() {
        let s = batch_script(
            Path::new("/opt/gf/grainflow"),
            Path::new("/d/it's.json"),
            Path::new("/d/out"),
            Path::new("/d/live"),
            4,
            250,
        );
        assert!(
            s.contains("exec '/opt/gf/grainflow' run '/d/it'\\''s.json' --out '/d/out' --threads 4 --live '/d/live'"),
            "{s}"
        );
    }
}
