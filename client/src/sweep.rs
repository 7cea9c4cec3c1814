//! `grainflow sweep SCENE --vary key=v1,v2,… [--vary …]`: submits a parameter sweep to a
//! grainflow server (`GRAINFLOW_SERVER`, token from `GRAINFLOW_TOKEN`), waits for it and
//! prints the table of points, states and headline figures (or the JSON view).

use grainflow_api::{ErrorBody, SweepAxis, SweepRequest, SweepView};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// What `grainflow sweep` was asked.
pub struct SweepArgs<'a> {
    pub scene: &'a Path,
    pub vary: &'a [String],
    pub set: &'a [String],
    pub server: &'a str,
    pub name: Option<String>,
    pub priority: i64,
    pub reuse: bool,
    pub no_wait: bool,
    pub json: bool,
}

/// `key=v1,v2,…` as a grid axis; each value is read as JSON (numbers, booleans) or else
/// taken as a string.
pub fn parse_vary(raw: &str) -> Result<SweepAxis, String> {
    let (key, values) = raw.split_once('=').ok_or_else(|| format!("--vary {raw}: expected key.path=v1,v2,…"))?;
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("--vary {raw}: empty key path"));
    }
    let values: Vec<serde_json::Value> = values
        .split(',')
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .map(|v| serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.to_string())))
        .collect();
    if values.is_empty() {
        return Err(format!("--vary {raw}: no values"));
    }
    Ok(SweepAxis { key: key.to_string(), values })
}

fn client() -> Result<(reqwest::blocking::Client, Option<String>), String> {
    let token = std::env::var("GRAINFLOW_TOKEN").ok().filter(|t| !t.is_empty());
    let client = reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .map_err(|e| format!("http client: {e}"))?;
    Ok((client, token))
}

fn with_token(request: reqwest::blocking::RequestBuilder, token: &Option<String>) -> reqwest::blocking::RequestBuilder {
    match token {
        Some(t) => request.bearer_auth(t),
        None => request,
    }
}

/// A 2xx body as `T`, or the server's error as one readable message.
fn read<T: serde::de::DeserializeOwned>(response: reqwest::blocking::Response) -> Result<T, String> {
    let status = response.status();
    let text = response.text().map_err(|e| format!("reading the reply: {e}"))?;
    if status.is_success() {
        return serde_json::from_str(&text).map_err(|e| format!("unexpected reply ({e}): {text}"));
    }
    match serde_json::from_str::<ErrorBody>(&text) {
        Ok(body) => {
            let mut message = format!("{status}: {}: {}", body.error.code, body.error.message);
            if !body.error.details.is_null() {
                message
                    .push_str(&format!("\n{}", serde_json::to_string_pretty(&body.error.details).unwrap_or_default()));
            }
            Err(message)
        }
        Err(_) => Err(format!("{status}: {text}")),
    }
}

fn figure(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| "-".to_string(), |v| format!("{v:.digits$}"))
}

/// The sweep as a text table.
pub fn table(view: &SweepView) -> String {
    let mut out = format!("sweep {} ({}), {} points\n", view.id, view.name, view.points.len());
    let mut header: Vec<String> = vec!["#".into()];
    header.extend(view.keys.iter().cloned());
    header.extend(["state", "wall_s", "psteps/s", "max_speed", "runout_m", "job"].map(String::from));
    let mut rows = vec![header];
    for p in &view.points {
        let mut row = vec![p.index.to_string()];
        for key in &view.keys {
            row.push(
                p.values.get(key).map_or_else(|| "-".to_string(), |v| v.to_string().trim_matches('"').to_string()),
            );
        }
        let state = match &p.reused_from {
            Some(_) => format!("{} (reused)", p.state),
            None => p.state.to_string(),
        };
        row.push(state);
        row.push(figure(p.figures.wall_time_s, 2));
        row.push(p.figures.particle_steps_per_second.map_or_else(|| "-".to_string(), |v| format!("{v:.3e}")));
        row.push(figure(p.figures.max_speed_m_s, 3));
        row.push(figure(p.figures.runout_m, 4));
        row.push(p.job_id.clone());
        rows.push(row);
    }
    let widths: Vec<usize> =
        (0..rows[0].len()).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
    for row in rows {
        let cells: Vec<String> = row.iter().zip(&widths).map(|(cell, w)| format!("{cell:<w$}")).collect();
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

fn submit_and_wait(args: &SweepArgs) -> Result<SweepView, String> {
    let scene = std::fs::read_to_string(args.scene).map_err(|e| format!("{}: {e}", args.scene.display()))?;
    let format = if args.scene.extension().and_then(|e| e.to_str()) == Some("json") { "json" } else { "toml" };
    let grid = args.vary.iter().map(|v| parse_vary(v)).collect::<Result<Vec<_>, _>>()?;
    if grid.is_empty() {
        return Err("give at least one --vary key=v1,v2,…".to_string());
    }
    let request = SweepRequest {
        scene,
        format: Some(format.to_string()),
        name: args.name.clone(),
        overrides: args.set.to_vec(),
        grid,
        points: Vec::new(),
        priority: args.priority,
        reuse: args.reuse,
    };
    let (client, token) = client()?;
    let base = format!("{}{}", args.server.trim_end_matches('/'), grainflow_api::API_PREFIX);
    let response = with_token(client.post(format!("{base}/sweeps")), &token)
        .json(&request)
        .send()
        .map_err(|e| format!("cannot reach {}: {e}", args.server))?;
    let mut view: SweepView = read(response)?;
    if !args.json {
        eprintln!("submitted sweep {} with {} points", view.id, view.points.len());
    }
    let mut last = String::new();
    while !args.no_wait && !view.done {
        std::thread::sleep(Duration::from_secs(1));
        let response = with_token(client.get(format!("{base}/sweeps/{}", view.id)), &token)
            .send()
            .map_err(|e| format!("cannot reach {}: {e}", args.server))?;
        view = read(response)?;
        let counts: Vec<String> = view.counts.iter().map(|(state, n)| format!("{state} {n}")).collect();
        let line = counts.join(", ");
        if !args.json && line != last {
            eprintln!("  {line}");
            last = line;
        }
    }
    Ok(view)
}

pub fn run(args: SweepArgs) -> ExitCode {
    match submit_and_wait(&args) {
        Ok(view) => {
            if args.json {
                println!("{}", serde_json::to_string_pretty(&view).unwrap_or_default());
            } else {
                print!("{}", table(&view));
            }
            let failed =
                view.points.iter().any(|p| p.state.is_terminal() && p.state != grainflow_api::JobState::Succeeded);
            if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS }
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::parse_vary;

    #[test]
    fn vary_values_are_numbers_or_strings() {
        let axis = parse_vary("materials.0.mu_s=0.3, 0.4,abc").unwrap();
        assert_eq!(axis.key, "materials.0.mu_s");
        assert_eq!(axis.values, vec![serde_json::json!(0.3), serde_json::json!(0.4), serde_json::json!("abc")]);
        assert!(parse_vary("novalues=").is_err());
        assert!(parse_vary("=1,2").is_err());
    }
}
