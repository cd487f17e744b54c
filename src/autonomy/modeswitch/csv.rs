//! Researchers' feature files: CSV with the header `distance,alignment,mode` — distance (m),
//! alignment (rad, the angle of [`features`](fn@super::features)) and mode (0 translation,
//! 1 wrist). Errors name the file, line, field and value.

use std::io::Write;
use std::path::Path;

use super::demo::{Demonstration, ModeClass};
use super::features::sample_features;

/// The header, in this order.
pub const HEADER: [&str; 3] = ["distance", "alignment", "mode"];

/// A problem with a feature file.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    #[error("{file}: {message}")]
    File { file: String, message: String },
    #[error("{file}:{line}: field '{field}' = '{value}': {reason}")]
    Field {
        file: String,
        line: u64,
        field: &'static str,
        value: String,
        reason: &'static str,
    },
}

/// Feature vectors and labels of a file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeatureSet {
    pub x: Vec<[f64; 2]>,
    pub y: Vec<ModeClass>,
}

/// Reads a feature file (a header line, then one sample per line; blank lines are skipped).
pub fn read_features(path: &Path) -> Result<FeatureSet, CsvError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CsvError::File {
        file: file.clone(),
        message: e.to_string(),
    })?;
    parse_features(&text, &file)
}

/// Parses feature CSV text; `file` names it in errors.
pub fn parse_features(text: &str, file: &str) -> Result<FeatureSet, CsvError> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let file_err = |message: String| CsvError::File {
        file: file.to_string(),
        message,
    };
    let header = r
        .headers()
        .map_err(|e| file_err(format!("cannot read the header: {e}")))?
        .clone();
    let got: Vec<&str> = header.iter().collect();
    if got != HEADER {
        return Err(file_err(format!(
            "line 1: header is '{}', expected '{}'",
            got.join(","),
            HEADER.join(",")
        )));
    }
    let mut out = FeatureSet::default();
    for rec in r.records() {
        let rec = rec.map_err(|e| file_err(e.to_string()))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if rec.iter().all(|f| f.is_empty()) {
            continue;
        }
        if rec.len() != 3 {
            return Err(file_err(format!(
                "line {line}: {} fields, expected 3 ({})",
                rec.len(),
                HEADER.join(",")
            )));
        }
        let field = |i: usize, reason: &'static str| CsvError::Field {
            file: file.to_string(),
            line,
            field: HEADER[i],
            value: rec[i].to_string(),
            reason,
        };
        let mut v = [0.0; 2];
        for (i, slot) in v.iter_mut().enumerate() {
            *slot = match rec[i].parse::<f64>() {
                Ok(x) if x.is_finite() && x >= 0.0 => x,
                _ => return Err(field(i, "expected a finite number ≥ 0")),
            };
        }
        let mode = rec[2]
            .parse::<u8>()
            .ok()
            .and_then(ModeClass::from_label)
            .ok_or_else(|| field(2, "expected 0 (translation) or 1 (wrist)"))?;
        out.x.push(v);
        out.y.push(mode);
    }
    Ok(out)
}

/// Writes the demonstrations' features (one line per sample, in order).
pub fn write_features(path: &Path, demos: &[Demonstration]) -> Result<usize, CsvError> {
    let file_err = |e: std::io::Error| CsvError::File {
        file: path.display().to_string(),
        message: e.to_string(),
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(file_err)?);
    writeln!(w, "{}", HEADER.join(",")).map_err(file_err)?;
    let mut n = 0;
    for s in demos.iter().flat_map(|d| &d.samples) {
        let [d, a] = sample_features(s);
        writeln!(w, "{d},{a},{}", s.mode.label()).map_err(file_err)?;
        n += 1;
    }
    w.flush().map_err(file_err)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_files_parse_and_bad_ones_name_line_field_and_value() {
        let ok = parse_features(
            "distance,alignment,mode\n0.5,1.25,1\n\n0.1, 0.0 ,0\n",
            "f.csv",
        )
        .unwrap();
        assert_eq!(ok.x, vec![[0.5, 1.25], [0.1, 0.0]]);
        assert_eq!(ok.y, vec![ModeClass::Wrist, ModeClass::Translation]);
        let e = parse_features("distance,alignment,mode\n0.5,1.25,1\n0.2,abc,0\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.csv:3: field 'alignment' = 'abc': expected a finite number ≥ 0"
        );
        let e = parse_features("distance,alignment,mode\n0.5,1.25,2\n", "f.csv").unwrap_err();
        assert!(e.to_string().contains("f.csv:2: field 'mode' = '2'"), "{e}");
        let e = parse_features("d,a,m\n", "f.csv").unwrap_err();
        assert!(
            e.to_string().contains("expected 'distance,alignment,mode'"),
            "{e}"
        );
        let e = parse_features("distance,alignment,mode\n0.5,1\n", "f.csv").unwrap_err();
        assert!(e.to_string().contains("line 2: 2 fields"), "{e}");
        assert!(parse_features("distance,alignment,mode\nNaN,1,0\n", "f").is_err());
    }
}
