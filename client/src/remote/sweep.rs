//! `grainflow sweep SCENE --vary key=v1,v2,… [--vary …]`: submits a parameter sweep through the shared HTTP client, waits for it and prints the table of points (or the JSON view).

use super::error::CliError;
use super::http::Server;
use grainflow_api::{ErrorBody, SweepAxis, SweepRequest, SweepView};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// What `grainflow sweep` was asked.
pub struct SweepArgs<'a> {
    pub scene: &'a Path,
    pub vary: &'a [String],
    pub set: &'a [String],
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

/// Submits the sweep; a rejected scene is an `InvalidScene` (exit code 2) like `submit`.
async fn submit_and_wait(server: &Server, args: &SweepArgs<'_>) -> Result<SweepView, CliError> {
    let scene = std::fs::read_to_string(args.scene)
        .map_err(|e| CliError::Other(format!("cannot read {}: {e}", args.scene.display())))?;
    let format = if args.scene.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) { "json" } else { "toml" };
    let grid = args.vary.iter().map(|v| parse_vary(v)).collect::<Result<Vec<_>, _>>().map_err(CliError::Other)?;
    if grid.is_empty() {
        return Err(CliError::Other("give at least one --vary key=v1,v2,…".to_string()));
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
    let post = server.request(reqwest::Method::POST, "/sweeps").json(&request);
    let mut view: SweepView = match server.json(post, None).await {
        Ok(view) => view,
        Err(CliError::Api { status: 422, body }) => return Err(invalid(args.scene, body)),
        Err(e) => return Err(e),
    };
    if !args.json {
        eprintln!("submitted sweep {} with {} points", view.id, view.points.len());
    }
    let mut last = String::new();
    while !args.no_wait && !view.done {
        tokio::time::sleep(Duration::from_secs(1)).await;
        view = server.json(server.request(reqwest::Method::GET, &format!("/sweeps/{}", view.id)), None).await?;
        let counts: Vec<String> = view.counts.iter().map(|(state, n)| format!("{state} {n}")).collect();
        let line = counts.join(", ");
        if !args.json && line != last {
            eprintln!("  {line}");
            last = line;
        }
    }
    Ok(view)
}

/// A 422 as compiler-style issues: a sweep's details list the points, each with its
/// `errors`; an issue every point shares (the base scene's) is printed once.
fn invalid(scene: &Path, body: ErrorBody) -> CliError {
    let mut issues = body.validation_issues();
    if issues.is_empty()
        && body.error.code == "invalid_scene"
        && let Some(points) = body.error.details.as_array()
    {
        for point in points {
            let errors = point.get("errors").cloned().unwrap_or_default();
            for issue in serde_json::from_value::<Vec<grainflow_api::ValidationIssue>>(errors).unwrap_or_default() {
                let same = |i: &grainflow_api::ValidationIssue| {
                    (i.line, i.column, &i.path, &i.message) == (issue.line, issue.column, &issue.path, &issue.message)
                };
                if !issues.iter().any(same) {
                    issues.push(issue);
                }
            }
        }
    }
    if issues.is_empty() {
        return CliError::Api { status: 422, body };
    }
    CliError::InvalidScene { file: scene.display().to_string(), issues }
}

/// `grainflow sweep`: exit 0 when every point succeeded, 1 when one did not; the
/// remote commands' codes (2 invalid scene, 3 unreachable, 4, 5 token refused) otherwise.
pub async fn run(server: &Server, args: SweepArgs<'_>) -> Result<ExitCode, CliError> {
    let view = submit_and_wait(server, &args).await?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&view).unwrap_or_default());
    } else {
        print!("{}", table(&view));
    }
    let failed = view.points.iter().any(|p| p.state.is_terminal() && p.state != grainflow_api::JobState::Succeeded);
    Ok(if failed { ExitCode::FAILURE } else { ExitCode::SUCCESS })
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
