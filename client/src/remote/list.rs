//! `grainflow list [--state S]`: the server's jobs as an aligned table.

use super::error::CliError;
use super::format::{duration, print_json, short_time, table, wall_s};
use super::http::Server;
use grainflow_api::{JobList, JobState};
use std::process::ExitCode;

pub async fn run(server: &Server, state: Option<JobState>, limit: u32, json: bool) -> Result<ExitCode, CliError> {
    let mut request = server.request(reqwest::Method::GET, "/jobs").query(&[("limit", limit.to_string())]);
    if let Some(state) = state {
        request = request.query(&[("state", state.as_str())]);
    }
    let list: JobList = server.json(request, None).await?;
    if json {
        print_json(&list);
        return Ok(ExitCode::SUCCESS);
    }
    if list.jobs.is_empty() {
        match state {
            Some(s) => eprintln!("no {s} jobs"),
            None => eprintln!("no jobs yet; submit one with `grainflow submit SCENE`"),
        }
        return Ok(ExitCode::SUCCESS);
    }
    let rows: Vec<Vec<String>> = list
        .jobs
        .iter()
        .map(|j| {
            vec![
                j.id.clone(),
                j.state.to_string(),
                format!("{:.0}%", j.progress.fraction * 100.0),
                j.scene_name.clone(),
                j.owner.clone(),
                short_time(Some(&j.submitted_at)),
                wall_s(j).map_or("-".to_string(), duration),
            ]
        })
        .collect();
    print!("{}", table(&["ID", "STATE", "PROGRESS", "SCENE", "OWNER", "SUBMITTED", "WALL"], &rows));
    if list.next_offset.is_some() {
        eprintln!("showing {} of {} jobs (use --limit to see more)", list.jobs.len(), list.total);
    }
    Ok(ExitCode::SUCCESS)
}
