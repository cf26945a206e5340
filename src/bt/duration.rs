//! Durations as technicians write them (`2s`, `250 ms`, `1.5min`, `1h`) and as errand prints
//! them back. Node arguments of type `duration`, `--param`, `--max-time` and messages such as
//! `timed out after 2 s` all go through here.

/// Parses a duration: `2s`, `2 s`, `250ms`, `1.5min`, `1h`, or a plain number of seconds.
/// Returns seconds.
pub fn parse_duration(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+')))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let n: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a duration: write e.g. `2s`, `250ms` or `1.5min`"))?;
    let scale = match unit.trim() {
        "" | "s" | "sec" | "secs" | "second" | "seconds" => 1.0,
        "ms" | "msec" | "millis" => 0.001,
        "min" | "mins" | "minute" | "minutes" => 60.0,
        "h" | "hr" | "hour" | "hours" => 3600.0,
        other => {
            return Err(format!(
                "unknown time unit `{other}` in `{s}`: use ms, s, min or h"
            ));
        }
    };
    let v = n * scale;
    if !v.is_finite() || v < 0.0 {
        return Err(format!("`{s}` is not a duration of zero or more"));
    }
    Ok(v)
}

/// Formats seconds the way a technician writes them: `2 s`, `250 ms`, `1.5 min`.
pub fn format_seconds(s: f64) -> String {
    if s > 0.0 && s < 1.0 {
        format!("{} ms", trim_float(s * 1000.0))
    } else if s >= 120.0 {
        format!("{} min", trim_float(s / 60.0))
    } else {
        format!("{} s", trim_float(s))
    }
}

fn trim_float(x: f64) -> String {
    let s = format!("{:.3}", x);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_in_the_units_technicians_use() {
        assert_eq!(parse_duration("2s"), Ok(2.0));
        assert_eq!(parse_duration("250 ms"), Ok(0.25));
        assert_eq!(parse_duration("1.5min"), Ok(90.0));
        assert_eq!(parse_duration("3"), Ok(3.0));
        assert!(parse_duration("5 parsecs").is_err());
        assert!(parse_duration("-1s").is_err());
        assert!(parse_duration("s").is_err());
    }

    #[test]
    fn seconds_printed_back_in_the_unit_that_reads_best() {
        assert_eq!(format_seconds(0.25), "250 ms");
        assert_eq!(format_seconds(2.0), "2 s");
        assert_eq!(format_seconds(90.0), "90 s");
        assert_eq!(format_seconds(150.0), "2.5 min");
    }
}
