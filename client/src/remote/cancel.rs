//! `grainflow cancel ID`: ask the server to stop a job.

use super::error::CliError;
use super::format::print_json;
use super::http::Server;
use grainflow_api::{JobState, JobView};
use std::process::ExitCode;

pub async fn run(server: &Server, id: &str, json: bool) -> Result<ExitCode, CliError> {
    let job: JobView =
        server.json(server.request(reqwest::Method::POST, &format!("/jobs/{id}/cancel")), Some(id)).await?;
    if json {
        print_json(&job);
    } else {
        match job.state {
            JobState::Cancelling => println!("job {id}: cancelling (the solver stops within a step)"),
            JobState::Cancelled => println!("job {id}: cancelled"),
            other => println!("job {id} is already {other}; nothing to cancel"),
        }
    }
    Ok(ExitCode::SUCCESS)
}
