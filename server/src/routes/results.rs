//! Stored results of a job: the listing with its manifest, one file (never outside the
//! job's directory; a running job's `log.txt` is its current attempt's), and all files as
//! one streamed tar archive, streamed in chunks.

use crate::auth::Caller;
use crate::error::ApiError;
use crate::state::AppState;
use crate::worker::{attempt_dir, job_dir};
use axum::body::{Body, Bytes};
use axum::extract::{Extension, Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use grainflow_api::{FileEntry, ResultsView};
use std::path::{Component, Path as FsPath, PathBuf};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/jobs/{id}/results", get(listing))
        .route("/jobs/{id}/results/archive", get(archive))
        .route("/jobs/{id}/results/files/{*path}", get(file))
}

/// The job's result directory, 404 when the job or its directory does not exist.
async fn existing_dir(
    state: &AppState,
    caller: &Caller,
    id: &str,
) -> Result<(PathBuf, crate::store::JobRow), ApiError> {
    let row = state.store.get(id).await?.ok_or_else(|| ApiError::not_found("job"))?;
    caller.check(&row)?;
    let dir = job_dir(state, id);
    if !dir.is_dir() {
        return Err(ApiError::not_found("results of this job"));
    }
    Ok((dir, row))
}

fn collect_files(root: &FsPath, dir: &FsPath, out: &mut Vec<FileEntry>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        match entry.file_type() {
            Ok(t) if t.is_dir() => collect_files(root, &path, out),
            Ok(t) if t.is_file() => {
                let rel = path.strip_prefix(root).unwrap_or(&path);
                let rel: Vec<String> = rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect();
                out.push(FileEntry { path: rel.join("/"), size_bytes: entry.metadata().map_or(0, |m| m.len()) });
            }
            _ => {}
        }
    }
}

async fn listing(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Json<ResultsView>, ApiError> {
    let (dir, row) = existing_dir(&state, &caller, &id).await?;
    let manifest = match tokio::fs::read(dir.join("manifest.json")).await {
        Ok(bytes) => serde_json::from_slice(&bytes).ok(),
        Err(_) => None,
    };
    let root = dir.clone();
    let mut files = tokio::task::spawn_blocking(move || {
        let mut files = Vec::new();
        collect_files(&root, &root, &mut files);
        files
    })
    .await
    .map_err(ApiError::internal)?;
    files.sort_by(|a, b| a.path.cmp(&b.path));
    let total_size_bytes = files.iter().map(|f| f.size_bytes).sum();
    Ok(Json(ResultsView {
        job_id: id.clone(),
        state: row.job_state(),
        manifest,
        files,
        total_size_bytes,
        archive: grainflow_api::JobLinks::for_job(&id).archive,
    }))
}

/// Resolves a client path inside `root`, refusing anything that could leave it.
fn resolve_inside(root: &FsPath, requested: &str) -> Result<PathBuf, ApiError> {
    let refused = || ApiError::bad_request("file path must stay inside the job's result directory");
    let rel = FsPath::new(requested);
    if requested.is_empty() || requested.contains('\\') || !rel.components().all(|c| matches!(c, Component::Normal(_)))
    {
        return Err(refused());
    }
    let root = root.canonicalize().map_err(|_| ApiError::not_found("results"))?;
    let full = root.join(rel).canonicalize().map_err(|_| ApiError::not_found("file"))?;
    if !full.starts_with(&root) {
        return Err(refused());
    }
    if !full.is_file() {
        return Err(ApiError::not_found("file"));
    }
    Ok(full)
}

fn content_type(path: &FsPath) -> &'static str {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => "application/json",
        Some("csv") => "text/csv; charset=utf-8",
        Some("txt") => "text/plain; charset=utf-8",
        Some("vtu") | Some("pvd") => "application/xml",
        _ => "application/octet-stream",
    }
}

async fn file(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path((id, path)): Path<(String, String)>,
) -> Result<Response, ApiError> {
    let row = state.store.get(&id).await?.ok_or_else(|| ApiError::not_found("job"))?;
    caller.check(&row)?;
    // While a job runs, its log is the log of the attempt holding the lease (nothing of
    // an attempt is published before it finishes).
    let live = match (&row.lease_token, path.as_str()) {
        (Some(token), "log.txt") if !row.job_state().is_terminal() => Some(attempt_dir(&state, &id, token)),
        _ => None,
    };
    let dir = match live {
        Some(dir) if dir.is_dir() => dir,
        _ => existing_dir(&state, &caller, &id).await?.0,
    };
    let full = resolve_inside(&dir, &path)?;
    let file = tokio::fs::File::open(&full).await?;
    let length = file.metadata().await?.len();
    // Streamed in chunks: memory per download stays one chunk, whatever the file's size.
    let stream = futures_util::stream::unfold(file, |mut file| async move {
        let mut chunk = vec![0u8; FILE_CHUNK];
        match tokio::io::AsyncReadExt::read(&mut file, &mut chunk).await {
            Ok(0) => None,
            Ok(n) => {
                chunk.truncate(n);
                Some((Ok::<_, std::io::Error>(Bytes::from(chunk)), file))
            }
            Err(e) => Some((Err(e), file)),
        }
    });
    Ok((
        [(header::CONTENT_TYPE, content_type(&full).to_string()), (header::CONTENT_LENGTH, length.to_string())],
        Body::from_stream(stream),
    )
        .into_response())
}

/// Bytes read and sent at a time by a file download.
const FILE_CHUNK: usize = 64 * 1024;

/// Sends what the tar builder writes to the response body in chunks.
struct ChannelWriter {
    tx: tokio::sync::mpsc::Sender<Bytes>,
    buffer: Vec<u8>,
}

impl ChannelWriter {
    const CHUNK: usize = 64 * 1024;
    fn push(&mut self) -> std::io::Result<()> {
        if self.buffer.is_empty() {
            return Ok(());
        }
        let chunk = Bytes::from(std::mem::take(&mut self.buffer));
        self.tx
            .blocking_send(chunk)
            .map_err(|_| std::io::Error::new(std::io::ErrorKind::BrokenPipe, "client went away"))
    }
}

impl std::io::Write for ChannelWriter {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        self.buffer.extend_from_slice(data);
        if self.buffer.len() >= Self::CHUNK {
            self.push()?;
        }
        Ok(data.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.push()
    }
}

async fn archive(
    State(state): State<AppState>,
    Extension(caller): Extension<Caller>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let (dir, _) = existing_dir(&state, &caller, &id).await?;
    let (tx, rx) = tokio::sync::mpsc::channel::<Bytes>(4);
    let prefix = id.clone();
    tokio::task::spawn_blocking(move || {
        let writer = ChannelWriter { tx, buffer: Vec::with_capacity(ChannelWriter::CHUNK) };
        let mut builder = tar::Builder::new(writer);
        builder.follow_symlinks(false);
        let written = builder
            .append_dir_all(&prefix, &dir)
            .and_then(|_| builder.into_inner())
            .and_then(|mut w| std::io::Write::flush(&mut w));
        if let Err(e) = written {
            tracing::warn!("archive of {prefix} incomplete: {e}");
        }
    });
    let stream = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|chunk| (Ok::<_, std::io::Error>(chunk), rx))
    });
    Ok((
        [
            (header::CONTENT_TYPE, "application/x-tar".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"{id}.tar\"")),
        ],
        Body::from_stream(stream),
    )
        .into_response())
}
