//! `grainflow-server`: parse the configuration, start the service, and shut it down
//! gracefully on ctrl-c or SIGTERM.

use clap::{Parser, Subcommand};
use grainflow_server::{Config, start};

/// grainflow simulation service (no subcommand: serve).
#[derive(Debug, Parser)]
#[command(name = "grainflow-server", version)]
struct Cli {
    #[command(flatten)]
    config: Config,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Manage users and tokens in the configured database.
    #[command(subcommand)]
    Admin(grainflow_server::admin::AdminCommand),
}

#[tokio::main]
async fn main() -> Result<(), grainflow_server::BoxError> {
    let cli = Cli::parse();
    let config = cli.config;
    if let Some(Command::Admin(command)) = cli.command {
        // Logs to stderr, so stdout is only the printed token or table.
        tracing_subscriber::fmt().with_writer(std::io::stderr).with_env_filter("warn").init();
        return grainflow_server::admin::run(&config, command).await;
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,sqlx=warn,tower_http=info".into()),
        )
        .init();
    let listener = tokio::net::TcpListener::bind(config.listen).await?;
    let service = start(config, listener).await?;
    shutdown_signal().await;
    tracing::info!("shutting down: re-queuing running jobs");
    service.shutdown().await;
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = terminate => {}
    }
}
