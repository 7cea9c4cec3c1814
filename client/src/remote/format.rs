//! Text output helpers: RFC 3339 times, durations, sizes, aligned tables, JSON.

use grainflow_api::JobView;

/// Seconds since the Unix epoch of an RFC 3339 UTC time as the server writes it
/// (`2025-01-02T03:04:05.678Z`); `None` for anything else.
pub fn parse_time(s: &str) -> Option<f64> {
    let s = s.strip_suffix('Z')?;
    let (date, time) = s.split_once('T')?;
    let mut d = date.split('-').map(|p| p.parse::<i64>().ok());
    let (y, m, day) = (d.next()??, d.next()??, d.next()??);
    let mut t = time.split(':');
    let (h, min) = (t.next()?.parse::<i64>().ok()?, t.next()?.parse::<i64>().ok()?);
    let sec: f64 = t.next()?.parse().ok()?;
    // Days from civil (Howard Hinnant's algorithm).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some((days * 86_400 + h * 3600 + min * 60) as f64 + sec)
}

/// `2025-01-02 03:04:05` from an RFC 3339 time, or `-`.
pub fn short_time(s: Option<&str>) -> String {
    match s {
        Some(s) if s.len() >= 19 => s[..19].replace('T', " "),
        Some(s) => s.to_string(),
        None => "-".to_string(),
    }
}

/// Wall time of a job: finished (or now) minus started.
pub fn wall_s(job: &JobView) -> Option<f64> {
    let start = parse_time(job.started_at.as_deref()?)?;
    let end = match job.finished_at.as_deref() {
        Some(f) => parse_time(f)?,
        None => std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).ok()?.as_secs_f64(),
    };
    Some((end - start).max(0.0))
}

/// `4.2 s`, `3 min 05 s`, `2 h 07 min`.
pub fn duration(s: f64) -> String {
    if !s.is_finite() {
        return "-".to_string();
    }
    let total = s.round() as u64;
    if s < 60.0 {
        format!("{s:.1} s")
    } else if total < 3600 {
        format!("{} min {:02} s", total / 60, total % 60)
    } else {
        format!("{} h {:02} min", total / 3600, total / 60 % 60)
    }
}

/// `512 B`, `3.4 KiB`, `12.0 MiB`.
pub fn size(bytes: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if bytes < 1024 {
        return format!("{bytes} B");
    }
    let mut v = bytes as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit < UNITS.len() - 1 {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// Left-aligned columns separated by two spaces, the last column unpadded.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    let mut line = |cells: Vec<&str>| {
        let last = cells.len().saturating_sub(1);
        for (i, cell) in cells.iter().enumerate() {
            out.push_str(cell);
            if i < last {
                out.push_str(&" ".repeat(widths[i] - cell.chars().count() + 2));
            }
        }
        out.push('\n');
    };
    line(header.to_vec());
    for row in rows {
        line(row.iter().map(String::as_str).collect());
    }
    out
}

/// Prints a value as pretty JSON on stdout.
pub fn print_json<T: serde::Serialize>(value: &T) {
    println!("{}", serde_json::to_string_pretty(value).unwrap_or_else(|_| "null".to_string()));
}

/// The job's state and the part of the job a person wants to see, as `key: value` lines.
pub fn job_details(job: &JobView) -> String {
    let mut rows = vec![
        ("id", job.id.clone()),
        ("state", job.state.to_string()),
        ("scene", format!("{} (sha256 {})", job.scene_name, &job.scene_sha256[..job.scene_sha256.len().min(12)])),
        ("owner", job.owner.clone()),
        (
            "progress",
            format!(
                "{:.1}%, t = {:.4} s, step {}",
                job.progress.fraction * 100.0,
                job.progress.time_s,
                job.progress.step
            ),
        ),
        ("submitted", short_time(Some(&job.submitted_at))),
        ("started", short_time(job.started_at.as_deref())),
        ("finished", short_time(job.finished_at.as_deref())),
        ("wall time", wall_s(job).map_or("-".to_string(), duration)),
        ("attempts", format!("{} of {}", job.attempts, job.max_attempts)),
    ];
    if let Some(bytes) = job.result_size_bytes {
        rows.push(("results", size(bytes)));
    }
    if let Some(error) = &job.error {
        rows.push(("error", error.clone()));
    }
    if let Some(diagnosis) = &job.diagnosis {
        rows.push(("diagnosis", diagnosis_text(diagnosis)));
    }
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    rows.iter().map(|(k, v)| format!("{k:<width$}  {v}\n")).collect()
}

/// A guard diagnosis as one line of `key = value` pairs.
pub fn diagnosis_text(diagnosis: &serde_json::Value) -> String {
    match diagnosis.as_object() {
        Some(map) => map
            .iter()
            .map(|(k, v)| match v {
                serde_json::Value::String(s) => format!("{k} = {s}"),
                other => format!("{k} = {other}"),
            })
            .collect::<Vec<_>>()
            .join(", "),
        None => diagnosis.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_server_times() {
        assert_eq!(parse_time("1970-01-01T00:00:00.000Z"), Some(0.0));
        assert_eq!(parse_time("2000-03-01T00:00:01.500Z"), Some(951_868_801.5));
        assert_eq!(parse_time("yesterday"), None);
    }

    #[test]
    fn aligns_columns() {
        let t = table(&["A", "BB"], &[vec!["xyz".into(), "1".into()]]);
        assert_eq!(t, "A    BB\nxyz  1\n");
    }
}
