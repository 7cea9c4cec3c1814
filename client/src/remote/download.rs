//! `grainflow download ID [--out DIR]`: fetch a job's result archive with a progress bar
//! and unpack it into `DIR/ID/`.

use super::error::CliError;
use super::format::{print_json, size};
use super::http::Server;
use grainflow_api::ResultsView;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

pub async fn run(server: &Server, id: &str, out: &Path, json: bool) -> Result<ExitCode, CliError> {
    let listing: ResultsView = server
        .json(server.request(reqwest::Method::GET, &format!("/jobs/{id}/results")), Some(id))
        .await
        .map_err(|e| match e {
            CliError::Api { status: 404, .. } => {
                CliError::Other(format!("job {id} has no results yet (it has not started running)"))
            }
            other => other,
        })?;
    if !listing.state.is_terminal() && !json {
        eprintln!("note: job {id} is {}; the results are incomplete", listing.state);
    }
    std::fs::create_dir_all(out).map_err(|e| CliError::Other(format!("cannot create {}: {e}", out.display())))?;
    let part = out.join(format!(".{id}.tar.part"));
    let result = fetch(server, id, &listing, &part, json).await.and_then(|bytes| {
        let dir = unpack(&part, out)?;
        Ok((bytes, dir))
    });
    let _ = std::fs::remove_file(&part);
    let (bytes, dir) = result?;
    if json {
        print_json(&serde_json::json!({
            "job_id": id,
            "state": listing.state,
            "directory": dir,
            "files": listing.files.len(),
            "archive_bytes": bytes,
        }));
    } else {
        println!("{} files ({}) in {}", listing.files.len(), size(listing.total_size_bytes), dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Streams the archive into `part`, returning its size.
async fn fetch(server: &Server, id: &str, listing: &ResultsView, part: &Path, json: bool) -> Result<u64, CliError> {
    let mut response = server
        .send(
            server.request(reqwest::Method::GET, &listing.archive.replacen(grainflow_api::API_PREFIX, "", 1)),
            Some(id),
        )
        .await?;
    // A tar adds a 512-byte header per entry (directories too) and padding; the listing's
    // total plus that is close enough for the bar.
    let expected = listing.total_size_bytes + 1024 * (listing.files.len() as u64 + 4);
    let bar = (!json && std::io::stderr().is_terminal()).then(|| {
        let bar = ProgressBar::with_draw_target(Some(expected), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("downloading [{bar:32}] {bytes}/{total_bytes} {bytes_per_sec} ETA {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar
    });
    let mut file = std::fs::File::create(part)
        .map(std::io::BufWriter::new)
        .map_err(|e| CliError::Other(format!("cannot write {}: {e}", part.display())))?;
    let mut received = 0u64;
    loop {
        let chunk = response.chunk().await.map_err(|e| {
            CliError::Network(format!(
                "the download of job {id} broke off after {}: {}",
                size(received),
                super::http::root_cause(&e)
            ))
        })?;
        let Some(chunk) = chunk else { break };
        file.write_all(&chunk).map_err(|e| CliError::Other(format!("cannot write {}: {e}", part.display())))?;
        received += chunk.len() as u64;
        if let Some(bar) = &bar {
            bar.set_length(expected.max(received));
            bar.set_position(received);
        }
    }
    file.flush().map_err(|e| CliError::Other(format!("cannot write {}: {e}", part.display())))?;
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    Ok(received)
}

/// Unpacks the archive (entries are `ID/...`) into `out`; returns `out/ID`.
fn unpack(part: &Path, out: &Path) -> Result<std::path::PathBuf, CliError> {
    let file =
        std::fs::File::open(part).map_err(|e| CliError::Other(format!("cannot read {}: {e}", part.display())))?;
    let mut archive = tar::Archive::new(std::io::BufReader::new(file));
    let mut top = None;
    for entry in archive.entries().map_err(|e| CliError::Other(format!("the archive is unreadable: {e}")))? {
        let mut entry = entry.map_err(|e| CliError::Other(format!("the archive is unreadable: {e}")))?;
        if top.is_none()
            && let Ok(path) = entry.path()
            && let Some(first) = path.components().next()
        {
            top = Some(out.join(first.as_os_str()));
        }
        // `unpack_in` refuses entries that would land outside `out`.
        entry.unpack_in(out).map_err(|e| CliError::Other(format!("cannot unpack into {}: {e}", out.display())))?;
    }
    top.ok_or_else(|| CliError::Other("the archive is empty".to_string()))
}
