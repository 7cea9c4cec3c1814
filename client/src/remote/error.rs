//! Errors of remote commands, each with a message for people and an exit code for scripts.

use grainflow_api::{ErrorBody, ValidationIssue};
use std::process::ExitCode;

/// Exit codes: 1 job failed or other error, 2 invalid scene, 3 server unreachable or the
/// connection broke, 4 no such job, 5 authentication needed, 130 job cancelled.
#[derive(Debug)]
pub enum CliError {
    /// Nothing answers at the server address.
    Unreachable { server: String, cause: String },
    /// The job id is unknown to the server.
    NoSuchJob { id: String },
    /// The server wants a (different) bearer token.
    Unauthorized { server: String, message: String },
    /// The scene was rejected; `file` is the local file name the issues refer to.
    InvalidScene { file: String, issues: Vec<ValidationIssue> },
    /// Any other error reply.
    Api { status: u16, body: ErrorBody },
    /// The connection broke or a reply could not be read.
    Network(String),
    /// Anything else (local files, bad arguments).
    Other(String),
}

impl CliError {
    pub fn exit_code(&self) -> ExitCode {
        ExitCode::from(match self {
            CliError::InvalidScene { .. } => 2,
            CliError::Unreachable { .. } | CliError::Network(_) => 3,
            CliError::NoSuchJob { .. } => 4,
            CliError::Unauthorized { .. } => 5,
            CliError::Api { .. } | CliError::Other(_) => 1,
        })
    }
}

/// One issue like a compiler: `file:line:col: error: key: reason`.
pub fn format_issue(file: &str, issue: &ValidationIssue) -> String {
    let mut s = file.to_string();
    if let Some(line) = issue.line {
        s.push_str(&format!(":{line}"));
        if let Some(column) = issue.column {
            s.push_str(&format!(":{column}"));
        }
    }
    if issue.path.is_empty() {
        format!("{s}: error: {}", issue.message)
    } else {
        format!("{s}: error: {}: {}", issue.path, issue.message)
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Unreachable { server, cause } => write!(
                f,
                "error: cannot reach the grainflow server at {server} ({cause})\n\
                 hint: is it running? Start it with `grainflow-server`, or point the CLI at it \
                 with --server URL or GRAINFLOW_SERVER"
            ),
            CliError::NoSuchJob { id } => {
                write!(f, "error: no job `{id}` on this server (see `grainflow list` for the jobs there)")
            }
            CliError::Unauthorized { server, message } => write!(
                f,
                "error: {server} refused the request: {message}\n\
                 hint: set GRAINFLOW_TOKEN to an API token for this server"
            ),
            CliError::InvalidScene { file, issues } => {
                for issue in issues {
                    writeln!(f, "{}", format_issue(file, issue))?;
                }
                write!(f, "{} error(s); nothing was submitted", issues.len())
            }
            CliError::Api { status, body } => {
                write!(f, "error: the server answered {status} {}: {}", body.error.code, body.error.message)
            }
            CliError::Network(message) => write!(f, "error: {message}"),
            CliError::Other(message) => write!(f, "error: {message}"),
        }
    }
}

impl std::error::Error for CliError {}
