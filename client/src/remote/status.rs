//! `grainflow status ID`: one job's state, progress, times and any error.

use super::error::CliError;
use super::format::{job_details, print_json};
use super::http::Server;
use grainflow_api::JobView;
use std::process::ExitCode;

pub async fn fetch(server: &Server, id: &str) -> Result<JobView, CliError> {
    server.json(server.request(reqwest::Method::GET, &format!("/jobs/{id}")), Some(id)).await
}

pub async fn run(server: &Server, id: &str, json: bool) -> Result<ExitCode, CliError> {
    let job = fetch(server, id).await?;
    if json {
        print_json(&job);
    } else {
        print!("{}", job_details(&job));
    }
    Ok(ExitCode::SUCCESS)
}
