//! `study.csv` and `table1.csv`: plain comma-separated files, one header line, no quoting (no
//! field can contain a comma). Floats are written in Rust's shortest round-trip form, so reading a
//! file back gives the same bits.

use std::fmt::Write as _;
use std::path::Path;
use std::str::FromStr;

use super::types::{Lumen, StudyCase, Table1Row};
use super::StudyOutputError;

/// The columns of `study.csv`, in order.
pub const STUDY_COLUMNS: [&str; 15] = [
    "severity",
    "severity_kind",
    "rheology",
    "geometry",
    "ffr",
    "ifr",
    "dp_mean_mmhg",
    "dp_peak_mmhg",
    "pa_mean_mmhg",
    "pd_mean_mmhg",
    "mld_mm",
    "mla_mm2",
    "mld_diameter_stenosis",
    "mla_area_stenosis",
    "wall_s",
];

/// The columns of `table1.csv`, in order.
pub const TABLE1_COLUMNS: [&str; 4] = [
    "severity",
    "severity_kind",
    "outlet_pressure_mmhg",
    "inlet_flow_mean_ml_s",
];

/// `study.csv` as text: the header line, then one line per case in the given order.
pub fn study_csv(cases: &[StudyCase]) -> String {
    let mut out = STUDY_COLUMNS.join(",");
    out.push('\n');
    for c in cases {
        // `{:?}` on f64 is the shortest text that parses back to the same bits.
        let _ = writeln!(
            out,
            "{:?},{},{},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            c.severity,
            c.severity_kind,
            c.rheology,
            c.geometry,
            c.ffr,
            c.ifr,
            c.dp_mean_mmhg,
            c.dp_peak_mmhg,
            c.pa_mean_mmhg,
            c.pd_mean_mmhg,
            c.lumen.mld_mm,
            c.lumen.mla_mm2,
            c.lumen.mld_diameter_stenosis,
            c.lumen.mla_area_stenosis,
            c.wall_s
        );
    }
    out
}

/// `table1.csv` as text: the header line, then one line per row in the given order.
pub fn table1_csv(rows: &[Table1Row]) -> String {
    let mut out = TABLE1_COLUMNS.join(",");
    out.push('\n');
    for r in rows {
        let _ = writeln!(
            out,
            "{:?},{},{:?},{:?}",
            r.severity, r.severity_kind, r.outlet_pressure_mmhg, r.inlet_flow_mean_ml_s
        );
    }
    out
}

/// Write `study.csv` (see [`study_csv`]) to `path`, replacing it whole (via a temporary file
/// and a rename): call it after each finished case to save progress.
pub fn write_study_csv(path: &Path, cases: &[StudyCase]) -> Result<(), StudyOutputError> {
    write_file(path, study_csv(cases).as_bytes())
}

/// Write `table1.csv` (see [`table1_csv`]) to `path`.
pub fn write_table1_csv(path: &Path, rows: &[Table1Row]) -> Result<(), StudyOutputError> {
    write_file(path, table1_csv(rows).as_bytes())
}

/// Read a `study.csv` written by [`write_study_csv`].
pub fn read_study_csv(path: &Path) -> Result<Vec<StudyCase>, StudyOutputError> {
    parse_study_csv(&read_file(path)?, &path.display().to_string())
}

/// Read a `table1.csv` written by [`write_table1_csv`].
pub fn read_table1_csv(path: &Path) -> Result<Vec<Table1Row>, StudyOutputError> {
    parse_table1_csv(&read_file(path)?, &path.display().to_string())
}

/// Parse `study.csv` text; `origin` names the source in errors (a path, or e.g. `"<memory>"`).
///
/// The header must be exactly [`STUDY_COLUMNS`]; blank lines are skipped; `\r\n` is accepted.
pub fn parse_study_csv(text: &str, origin: &str) -> Result<Vec<StudyCase>, StudyOutputError> {
    parse_rows(text, origin, &STUDY_COLUMNS, |f| {
        Ok(StudyCase {
            severity: f.get(0)?,
            severity_kind: f.get(1)?,
            rheology: f.get(2)?,
            geometry: f.get(3)?,
            ffr: f.get(4)?,
            ifr: f.get(5)?,
            dp_mean_mmhg: f.get(6)?,
            dp_peak_mmhg: f.get(7)?,
            pa_mean_mmhg: f.get(8)?,
            pd_mean_mmhg: f.get(9)?,
            lumen: Lumen {
                mld_mm: f.get(10)?,
                mla_mm2: f.get(11)?,
                mld_diameter_stenosis: f.get(12)?,
                mla_area_stenosis: f.get(13)?,
            },
            wall_s: f.get(14)?,
        })
    })
}

/// Parse `table1.csv` text; `origin` names the source in errors.
pub fn parse_table1_csv(text: &str, origin: &str) -> Result<Vec<Table1Row>, StudyOutputError> {
    parse_rows(text, origin, &TABLE1_COLUMNS, |f| {
        Ok(Table1Row {
            severity: f.get(0)?,
            severity_kind: f.get(1)?,
            outlet_pressure_mmhg: f.get(2)?,
            inlet_flow_mean_ml_s: f.get(3)?,
        })
    })
}

/// The fields of one data line, with what is needed to name a bad one.
struct Fields<'a> {
    origin: &'a str,
    line: usize,
    columns: &'a [&'static str],
    values: Vec<&'a str>,
}

impl Fields<'_> {
    fn get<T: FromStr>(&self, index: usize) -> Result<T, StudyOutputError>
    where
        T::Err: std::fmt::Display,
    {
        let value = self.values[index];
        value.parse().map_err(|e: T::Err| StudyOutputError::Field {
            file: self.origin.to_owned(),
            line: self.line,
            column: index + 1,
            field: self.columns[index],
            value: value.to_owned(),
            reason: e.to_string(),
        })
    }
}

fn parse_rows<T>(
    text: &str,
    origin: &str,
    columns: &[&'static str],
    row: impl Fn(&Fields<'_>) -> Result<T, StudyOutputError>,
) -> Result<Vec<T>, StudyOutputError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let (line, header) = lines.next().ok_or_else(|| StudyOutputError::Empty {
        file: origin.to_owned(),
    })?;
    let expected = columns.join(",");
    let found: Vec<&str> = header.split(',').map(str::trim).collect();
    if found != columns {
        return Err(StudyOutputError::Header {
            file: origin.to_owned(),
            line,
            found: header.to_owned(),
            expected,
        });
    }
    let mut out = Vec::new();
    for (line, text) in lines {
        let values: Vec<&str> = text.split(',').map(str::trim).collect();
        if values.len() != columns.len() {
            return Err(StudyOutputError::FieldCount {
                file: origin.to_owned(),
                line,
                found: values.len(),
                expected: columns.len(),
            });
        }
        out.push(row(&Fields {
            origin,
            line,
            columns,
            values,
        })?);
    }
    Ok(out)
}

/// Write through a temporary file renamed over `path`, so that a study interrupted while saving
/// leaves either the old table or the new one, never half a line to resume from.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), StudyOutputError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|source| StudyOutputError::Io {
            file: path.display().to_string(),
            source,
        })
}

fn read_file(path: &Path) -> Result<String, StudyOutputError> {
    std::fs::read_to_string(path).map_err(|source| StudyOutputError::Io {
        file: path.display().to_string(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::super::types::{Geometry, Rheology, SeverityKind};
    use super::*;

    fn case() -> StudyCase {
        StudyCase {
            severity: 0.7,
            severity_kind: SeverityKind::Area,
            rheology: Rheology::CarreauYasuda,
            geometry: Geometry::Irregular,
            ffr: 0.1 + 0.2,
            ifr: 1e-300,
            dp_mean_mmhg: 12.345678901234567,
            dp_peak_mmhg: f64::MAX,
            pa_mean_mmhg: 93.303,
            pd_mean_mmhg: -0.0,
            lumen: Lumen {
                mld_mm: 1.0 / 3.0,
                mla_mm2: 1e300,
                mld_diameter_stenosis: 0.3,
                mla_area_stenosis: f64::MIN_POSITIVE,
            },
            wall_s: 5e-324,
        }
    }

    #[test]
    fn extreme_floats_round_trip_bit_exactly() {
        let back = parse_study_csv(&study_csv(&[case()]), "<memory>").unwrap();
        let (a, b) = (case(), back[0]);
        for (x, y) in [
            (a.ffr, b.ffr),
            (a.ifr, b.ifr),
            (a.dp_mean_mmhg, b.dp_mean_mmhg),
            (a.dp_peak_mmhg, b.dp_peak_mmhg),
            (a.pd_mean_mmhg, b.pd_mean_mmhg),
            (a.lumen.mld_mm, b.lumen.mld_mm),
            (a.lumen.mla_mm2, b.lumen.mla_mm2),
            (a.lumen.mla_area_stenosis, b.lumen.mla_area_stenosis),
            (a.wall_s, b.wall_s),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        assert_eq!(a, b);
    }

    #[test]
    fn crlf_and_blank_lines_are_accepted() {
        let text = study_csv(&[case(), case()]).replace('\n', "\r\n\r\n");
        assert_eq!(parse_study_csv(&text, "x").unwrap().len(), 2);
    }

    #[test]
    fn wrong_field_count_names_the_line() {
        let mut text = table1_csv(&[]);
        text.push_str("0.4,area,106.154\n");
        let e = parse_table1_csv(&text, "t1.csv").unwrap_err();
        assert!(matches!(
            e,
            StudyOutputError::FieldCount {
                line: 2,
                found: 3,
                expected: 4,
                ..
            }
        ));
        assert!(e.to_string().starts_with("t1.csv:2:"), "{e}");
    }

    #[test]
    fn empty_file_is_an_error() {
        assert!(matches!(
            parse_study_csv("\n\n", "s.csv"),
            Err(StudyOutputError::Empty { .. })
        ));
    }
}
