//! The HTTP side of the CLI: server address, bearer token, JSON requests and error replies.

use super::error::CliError;
use grainflow_api::{API_PREFIX, ErrorBody};
use serde::de::DeserializeOwned;

/// A grainflow server and how to talk to it.
#[derive(Clone)]
pub struct Server {
    /// Base URL without a trailing slash, e.g. `http://127.0.0.1:8080`.
    pub base: String,
    pub token: Option<String>,
    pub client: reqwest::Client,
}

impl Server {
    pub fn new(base: &str, token: Option<String>) -> Result<Server, CliError> {
        let base = base.trim_end_matches('/').to_string();
        if !base.starts_with("http://") && !base.starts_with("https://") {
            return Err(CliError::Other(format!("server address `{base}` must start with http:// or https://")));
        }
        let client = reqwest::Client::builder()
            .user_agent(concat!("grainflow-cli/", env!("CARGO_PKG_VERSION")))
            .connect_timeout(std::time::Duration::from_secs(10))
            .build()
            .map_err(|e| CliError::Other(format!("cannot build the HTTP client: {e}")))?;
        Ok(Server { base, token: token.filter(|t| !t.is_empty()), client })
    }

    /// The URL of an API path such as `/jobs`.
    pub fn url(&self, path: &str) -> String {
        format!("{}{API_PREFIX}{path}", self.base)
    }

    /// The websocket URL of a job's stream.
    pub fn stream_url(&self, id: &str) -> String {
        let url = self.url(&format!("/jobs/{id}/stream"));
        let url = if let Some(rest) = url.strip_prefix("https://") {
            format!("wss://{rest}")
        } else {
            url.replacen("http://", "ws://", 1)
        };
        match &self.token {
            Some(token) => format!("{url}?token={}", percent_encode(token)),
            None => url,
        }
    }

    /// A request with the bearer token attached when there is one.
    pub fn request(&self, method: reqwest::Method, path: &str) -> reqwest::RequestBuilder {
        let request = self.client.request(method, self.url(path));
        match &self.token {
            Some(token) => request.bearer_auth(token),
            None => request,
        }
    }

    /// Sends a request; connection problems become `Unreachable`/`Network`, error replies
    /// become the matching error (`job_id` names the job a 404 is about).
    pub async fn send(
        &self,
        request: reqwest::RequestBuilder,
        job_id: Option<&str>,
    ) -> Result<reqwest::Response, CliError> {
        let response = request.send().await.map_err(|e| self.transport_error(e))?;
        if response.status().is_success() {
            return Ok(response);
        }
        Err(self.error_reply(response, job_id).await)
    }

    /// Sends a request and reads a JSON reply.
    pub async fn json<T: DeserializeOwned>(
        &self,
        request: reqwest::RequestBuilder,
        job_id: Option<&str>,
    ) -> Result<T, CliError> {
        let response = self.send(request, job_id).await?;
        response.json().await.map_err(|e| CliError::Network(format!("unreadable reply from {}: {e}", self.base)))
    }

    pub fn transport_error(&self, e: reqwest::Error) -> CliError {
        if e.is_connect() {
            CliError::Unreachable { server: self.base.clone(), cause: root_cause(&e) }
        } else if e.is_timeout() {
            CliError::Network(format!("the server at {} did not answer in time", self.base))
        } else {
            CliError::Network(format!("request to {} failed: {}", self.base, root_cause(&e)))
        }
    }

    async fn error_reply(&self, response: reqwest::Response, job_id: Option<&str>) -> CliError {
        let status = response.status().as_u16();
        let text = response.text().await.unwrap_or_default();
        let body: ErrorBody = serde_json::from_str(&text)
            .unwrap_or_else(|_| ErrorBody::new(format!("http_{status}"), text.chars().take(200).collect::<String>()));
        match (status, job_id) {
            (404, Some(id)) if body.error.code == "not_found" && body.error.message.starts_with("job") => {
                CliError::NoSuchJob { id: id.to_string() }
            }
            (401, _) | (403, _) => CliError::Unauthorized { server: self.base.clone(), message: body.error.message },
            _ => CliError::Api { status, body },
        }
    }
}

/// The innermost cause of an error, which is the readable one ("Connection refused").
pub fn root_cause(e: &(dyn std::error::Error + 'static)) -> String {
    let mut current = e;
    while let Some(next) = current.source() {
        current = next;
    }
    current.to_string()
}

fn percent_encode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}
