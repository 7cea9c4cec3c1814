//! `grainflow submit SCENE`: send a scene to the server and print the new job's id.

use super::error::CliError;
use super::format::print_json;
use super::http::Server;
use grainflow_api::{ErrorBody, JobView};
use std::path::Path;
use std::process::ExitCode;

/// What `submit` was asked to do.
pub struct SubmitArgs<'a> {
    pub scene: &'a Path,
    pub set: &'a [String],
    pub owner: Option<&'a str>,
    /// Return the finished result of an identical earlier job at once, if there is one.
    pub reuse: bool,
    /// Priority within the submitter's queue (higher first).
    pub priority: i64,
    pub json: bool,
}

/// Submits the scene; returns the created job.
pub async fn submit(server: &Server, args: &SubmitArgs<'_>) -> Result<JobView, CliError> {
    let text = std::fs::read_to_string(args.scene)
        .map_err(|e| CliError::Other(format!("cannot read {}: {e}", args.scene.display())))?;
    let is_json = args.scene.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let content_type = if is_json { "application/json" } else { "application/toml" };
    let mut request = server.request(reqwest::Method::POST, "/jobs").header("content-type", content_type).body(text);
    for o in args.set {
        request = request.header("x-grainflow-override", o);
    }
    if let Some(owner) = args.owner {
        request = request.header("x-grainflow-owner", owner);
    }
    if args.reuse {
        request = request.header("x-grainflow-reuse", "true");
    }
    if args.priority != 0 {
        request = request.header("x-grainflow-priority", args.priority.to_string());
    }
    match server.send(request, None).await {
        Ok(response) => response.json().await.map_err(|e| CliError::Network(format!("unreadable reply: {e}"))),
        Err(CliError::Api { status: 422, body }) => Err(invalid(args.scene, body)),
        Err(e) => Err(e),
    }
}

fn invalid(scene: &Path, body: ErrorBody) -> CliError {
    let issues = body.validation_issues();
    if issues.is_empty() {
        return CliError::Api { status: 422, body };
    }
    CliError::InvalidScene { file: scene.display().to_string(), issues }
}

/// `grainflow submit` without `--watch`.
pub async fn run(server: &Server, args: &SubmitArgs<'_>) -> Result<ExitCode, CliError> {
    let job = submit(server, args).await?;
    if args.json {
        print_json(&job);
    } else {
        println!("{}", job.id);
        eprintln!("submitted {} as job {} ({})", job.scene_name, job.id, job.state);
    }
    Ok(ExitCode::SUCCESS)
}
