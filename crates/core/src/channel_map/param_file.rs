//! ArduPilot parameter files (`.parm`, `.param`): one `NAME VALUE` a line.
//!
//! Input: the file's text. Output: a [`ParamTable`] (name → value, as written), or a
//! [`ParamFileError`] naming the 1-based line. Accepted: `#` starts a comment (whole line or
//! after the value); blank lines; name and value separated by spaces, tabs or a comma
//! (Mission Planner writes `NAME,VALUE`); names of 1..=16 characters `A-Z a-z 0-9 _`; a value
//! any finite number. A name given twice keeps the last value (as ArduPilot loads it).

use super::ParamTable;
use std::path::{Path, PathBuf};

/// Why a parameter file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ParamFileError {
    #[error("cannot read parameter file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("parameter file {path}, line {line}: {reason}")]
    Line {
        path: PathBuf,
        line: usize,
        reason: String,
    },
}

/// Read and parse the file at `path`.
pub fn load(path: &Path) -> Result<ParamTable, ParamFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| ParamFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parse `text`; `path` only names the file in errors.
pub fn parse(text: &str, path: &Path) -> Result<ParamTable, ParamFileError> {
    let mut table = ParamTable::new();
    for (i, raw) in text.lines().enumerate() {
        let bad = |reason: String| ParamFileError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            reason,
        };
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut fields = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty());
        let (Some(name), Some(value)) = (fields.next(), fields.next()) else {
            return Err(bad(format!("expected `NAME VALUE`, got `{line}`")));
        };
        if let Some(extra) = fields.next() {
            return Err(bad(format!("unexpected `{extra}` after the value")));
        }
        let name_ok =
            name.len() <= 16 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !name_ok {
            return Err(bad(format!(
                "bad parameter name `{name}` (1..=16 of A-Z a-z 0-9 _)"
            )));
        }
        let v: f64 = value
            .parse()
            .map_err(|_| bad(format!("{name}: `{value}` is not a number")))?;
        if !v.is_finite() {
            return Err(bad(format!("{name}: value must be finite, got {value}")));
        }
        table.insert(name.to_string(), v);
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.parm")
    }

    #[test]
    fn reads_spaces_tabs_commas_and_comments() {
        let t = parse(
            "# head\nSERVO1_FUNCTION  4\nSERVO2_FUNCTION\t19 # elevator\n\nSERVO3_MIN,1000\n",
            p(),
        )
        .unwrap();
        assert_eq!(t.len(), 3);
        assert_eq!(t["SERVO1_FUNCTION"], 4.0);
        assert_eq!(t["SERVO2_FUNCTION"], 19.0);
        assert_eq!(t["SERVO3_MIN"], 1000.0);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("A 1\nB x\n", p()).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("not a number"), "{e}");
        let e = parse("A 1\n\nB\n", p()).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("NAME VALUE"), "{e}");
        let e = parse("A 1 2\n", p()).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("unexpected"), "{e}");
        let e = parse("SERVO1-FUNCTION 1\n", p()).unwrap_err().to_string();
        assert!(e.contains("bad parameter name"), "{e}");
        let e = parse("A nan\n", p()).unwrap_err().to_string();
        assert!(e.contains("finite"), "{e}");
    }

    #[test]
    fn reads_the_recorded_vehicle_file_when_present() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let Some(path) = dir
            .ancestors()
            .map(|a| a.join("shared/data/arduplane/vehicle.parm"))
            .find(|p| p.exists())
        else {
            eprintln!("skipped: shared/data/arduplane/vehicle.parm not found above {dir:?}");
            return;
        };
        let t = load(&path).unwrap();
        assert_eq!(t["SERVO3_FUNCTION"], 70.0);
        assert!(t.len() > 500);
    }
}
