//! Commands against a grainflow server: the HTTP client, errors, and one module per command.

pub mod cancel;
pub mod download;
pub mod error;
pub mod format;
pub mod http;
pub mod list;
pub mod status;
pub mod submit;
pub mod sweep;
pub mod watch;

pub use error::CliError;
pub use http::Server;

use std::process::ExitCode;

/// Runs an async command on a small runtime and turns its error into a message and exit code.
pub fn block_on<F>(future: F) -> ExitCode
where
    F: std::future::Future<Output = Result<ExitCode, CliError>>,
{
    let runtime = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("error: cannot start the async runtime: {e}");
            return ExitCode::from(1);
        }
    };
    match runtime.block_on(future) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e}");
            e.exit_code()
        }
    }
}
