//! The output side of the study (issue #5): result tables, the seed-style figures and the
//! summary printed at the end.
//!
//! A study runner fills one [`StudyCase`] per severity × rheology × geometry and one
//! [`Table1Row`] per severity, keeps the 1D inlet-flow waveforms, and calls
//! [`write_study_outputs`], which writes into the output folder:
//! - `study.csv` ([`STUDY_COLUMNS`]) and `table1.csv` ([`TABLE1_COLUMNS`]), floats in shortest
//!   round-trip form so that [`read_study_csv`] gives back the same bits (a study resumes from its
//!   saved cases);
//! - `fig8_ffr`, `fig9_ifr`, `fig10_dp` (grouped bar charts with the clinical cut-offs) and
//!   `fig5_waveforms` (inlet flow over one cycle), each as `.svg` and `.png`.
//!
//! [`summary_table`] gives the fixed-width table for the terminal, [`table1_text`] the seed's
//! Table 1 as text; [`StudyCase::key`] identifies a case for resuming.
//!
//! ```no_run
//! use hemocosim::study::output::{
//!     read_study_csv, summary_table, write_study_outputs, Geometry, Lumen, Rheology,
//!     SeverityKind, StudyCase, Table1Row,
//! };
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let dir = std::path::Path::new("study-out");
//! // Resume: the cases already done (a damaged file is an error, not a fresh start).
//! let saved = dir.join("study.csv");
//! let mut cases = if saved.exists() { read_study_csv(&saved)? } else { Vec::new() };
//! cases.push(StudyCase {
//!     severity: 0.4,
//!     severity_kind: SeverityKind::Area,
//!     rheology: Rheology::Casson,
//!     geometry: Geometry::Irregular,
//!     ffr: 0.93,
//!     ifr: 0.95,
//!     dp_mean_mmhg: 6.1,
//!     dp_peak_mmhg: 14.8,
//!     pa_mean_mmhg: 93.0,
//!     pd_mean_mmhg: 86.9,
//!     lumen: Lumen {
//!         mld_mm: 2.26,
//!         mla_mm2: 4.0,
//!         mld_diameter_stenosis: 0.225,
//!         mla_area_stenosis: 0.40,
//!     },
//!     wall_s: 21.4,
//! });
//! let table1 = [Table1Row {
//!     severity: 0.4,
//!     severity_kind: SeverityKind::Area,
//!     outlet_pressure_mmhg: 106.154,
//!     inlet_flow_mean_ml_s: 1.3,
//! }];
//! // Inlet flow of the 1D run per severity: (t [s], Q [m³/s]) over one cycle.
//! let q: Vec<(f64, f64)> = (0..=100).map(|i| (0.008 * i as f64, 1.3e-6)).collect();
//! write_study_outputs(dir, &cases, &table1, &[("40 % area", q)])?;
//! print!("{}", summary_table(&cases));
//! # Ok(())
//! # }
//! ```
//!
//! The figures are written as SVG by this module and rasterised with `resvg`, with the text in
//! DejaVu Sans embedded in the binary (`builtin/`), so the PNGs are the same on every machine.
//! Everything here is presentation: pressures in mmHg and flows in mL/s, named in the column
//! names; the solvers stay in SI.

pub(crate) mod charts;
mod csv;
mod summary;
pub(crate) mod svg;
mod types;

use std::path::{Path, PathBuf};

pub use charts::{
    fig10_dp, fig5_waveforms, fig8_ffr, fig9_ifr, Figure, FIGURE_HEIGHT, FIGURE_WIDTH, PNG_SCALE,
};
pub(crate) use charts::{AXIS_STYLE, GRID_STYLE};
pub use csv::{
    parse_study_csv, parse_table1_csv, read_study_csv, read_table1_csv, study_csv, table1_csv,
    write_study_csv, write_table1_csv, STUDY_COLUMNS, TABLE1_COLUMNS,
};
pub use summary::{ffr_flagged, ifr_flagged, summary_table, table1_text};
pub use types::{
    CaseKey, Geometry, Lumen, Rheology, SeverityKind, StudyCase, Table1Row, UnknownName,
};

/// What can go wrong writing or reading study outputs. `file` is a path or the origin name
/// given to a parse function; `line` and `column` count from 1.
#[derive(Debug, thiserror::Error)]
pub enum StudyOutputError {
    /// Reading or writing a file failed.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{file}: empty file, expected a header line")]
    Empty {
        /// The file.
        file: String,
    },
    /// The header line is not the expected column list.
    #[error("{file}:{line}: header is `{found}`, expected `{expected}`")]
    Header {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// The header found.
        found: String,
        /// The header expected.
        expected: String,
    },
    /// A data line has the wrong number of fields.
    #[error("{file}:{line}: {found} fields, expected {expected}")]
    FieldCount {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// Fields found.
        found: usize,
        /// Fields expected.
        expected: usize,
    },
    /// A field does not parse.
    #[error("{file}:{line}: column {column} `{field}`: cannot read `{value}`: {reason}")]
    Field {
        /// The file.
        file: String,
        /// Line number.
        line: usize,
        /// Column number.
        column: usize,
        /// Column name.
        field: &'static str,
        /// The text of the field.
        value: String,
        /// Why it does not parse.
        reason: String,
    },
    /// A figure was asked for with no data.
    #[error("{figure}: no data to plot")]
    NoData {
        /// The figure.
        figure: String,
    },
    /// A bar chart's cases measure severity in different ways.
    #[error("{figure}: cases mix severity kinds `{first}` and `{other}`")]
    MixedSeverityKinds {
        /// The figure.
        figure: String,
        /// Kind of the first case.
        first: SeverityKind,
        /// A different kind found.
        other: SeverityKind,
    },
    /// A plotted value is NaN or infinite.
    #[error("{figure}: {quantity} of case {case} is not finite")]
    NonFinite {
        /// The figure.
        figure: String,
        /// The case.
        case: String,
        /// The quantity plotted.
        quantity: &'static str,
    },
    /// Two cases have the same severity, rheology and geometry.
    #[error("{figure}: case {case} appears more than once")]
    DuplicateCase {
        /// The figure.
        figure: String,
        /// The case.
        case: String,
    },
    /// A figure's labels and values differ in number (e.g. input names and their indices).
    #[error("{figure}: {labels} labels for {values} values")]
    LabelCount {
        /// The figure.
        figure: String,
        /// Labels given.
        labels: usize,
        /// Values given.
        values: usize,
    },
    /// A waveform series is unusable.
    #[error("{figure}: {reason}")]
    Waveform {
        /// The figure.
        figure: String,
        /// What is wrong.
        reason: String,
    },
    /// Rasterising the SVG failed.
    #[error("{figure}: rendering PNG: {reason}")]
    Render {
        /// The figure.
        figure: String,
        /// The renderer's error.
        reason: String,
    },
}

/// Write every study output into `dir` (created if missing): `study.csv`, `table1.csv`, and the
/// four figures as `.svg` and `.png`. `waveforms` are the 1D inlet flows for
/// [`fig5_waveforms`], `(label, [(t [s], Q [m³/s])])`; with none, Fig. 5 is skipped. Returns the
/// paths written, in that order.
pub fn write_study_outputs<L: AsRef<str>>(
    dir: &Path,
    cases: &[StudyCase],
    table1: &[Table1Row],
    waveforms: &[(L, Vec<(f64, f64)>)],
) -> Result<Vec<PathBuf>, StudyOutputError> {
    std::fs::create_dir_all(dir).map_err(|source| StudyOutputError::Io {
        file: dir.display().to_string(),
        source,
    })?;
    let mut written = Vec::new();
    let study = dir.join("study.csv");
    write_study_csv(&study, cases)?;
    written.push(study);
    let t1 = dir.join("table1.csv");
    write_table1_csv(&t1, table1)?;
    written.push(t1);
    for fig in [fig8_ffr(cases)?, fig9_ifr(cases)?, fig10_dp(cases)?] {
        written.extend(fig.write(dir)?);
    }
    if !waveforms.is_empty() {
        written.extend(fig5_waveforms(waveforms)?.write(dir)?);
    }
    Ok(written)
}
