//! The files of a patient run: `lesions.csv` (a row per lesion: grading and indices),
//! `summary.json` ([`PatientSummary`]), `tree.png` (the tree coloured by the hyperaemic
//! pressure ratio P / P_a along it, from the 1D network alone), `pressure_<lesion>.png` (the
//! mean pressure along each lesion's vessel at rest and in hyperaemia) with their SVGs, and
//! `report.html` (one self-contained page: [`super::report`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::centerline::Centerline;
use super::figures::{pressure_figure, tree_figure};
use super::outcome::{LesionOutcome, PatientSummary};
use super::report::report_html;
use super::run::{PatientError, PatientRun};
use crate::clinical::FFR_CUTOFF;
use crate::units::MM_M;

/// `lesions.csv`: one row per lesion; empty cells where a run gave no value.
pub fn lesions_csv(lesions: &[LesionOutcome]) -> String {
    let mut out = String::from(
        "lesion,branch,vessel,start_mm,end_mm,mld_position_mm,length_mm,mld_mm,\
         reference_diameter_mm,ds,area_stenosis,span_from_mm,span_to_mm,ffr,ifr,pd_pa_rest,\
         dp_rest_mmhg,dp_hyperaemia_mmhg,pa_hyperaemia_mmhg,pd_hyperaemia_mmhg,error\n",
    );
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    for l in lesions {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"",
            l.id,
            l.branch,
            l.vessel,
            l.start_mm,
            l.end_mm,
            l.mld_position_mm,
            l.length_mm,
            l.mld_mm,
            l.reference_diameter_mm,
            l.ds,
            l.area_stenosis,
            l.span_mm[0],
            l.span_mm[1],
            opt(l.ffr),
            opt(l.ifr),
            opt(l.pd_pa_rest),
            opt(l.dp_rest_mmhg),
            opt(l.dp_hyperaemia_mmhg),
            opt(l.pa_hyperaemia_mmhg),
            opt(l.pd_hyperaemia_mmhg),
            l.error.as_deref().unwrap_or("").replace('"', "'")
        )
        .unwrap();
    }
    out
}

/// Writes every file of the run into `dir`; returns their paths.
pub fn write_outputs(
    dir: &Path,
    c: &Centerline,
    run: &PatientRun,
    summary: &PatientSummary,
) -> Result<Vec<PathBuf>, PatientError> {
    let io = |path: &Path, e: String| PatientError::Io {
        path: path.into(),
        reason: e,
    };
    let mut files = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), PatientError> {
        let p = dir.join(name);
        std::fs::write(&p, bytes).map_err(|e| io(&p, e.to_string()))?;
        files.push(p);
        Ok(())
    };
    put("lesions.csv", lesions_csv(&run.lesions).as_bytes())?;
    let json = serde_json::to_string_pretty(summary).expect("the summary serialises");
    put("summary.json", json.as_bytes())?;

    // the hyperaemic pressure ratio along the tree, against the ostium's mean pressure
    let p_a = run.p_aortic_hyperaemia_mmhg;
    let along: Vec<(u32, Vec<(f64, f64)>)> = run
        .pressures
        .iter()
        .map(|v| {
            let pts =
                v.x.iter()
                    .zip(&v.hyperaemia_mmhg)
                    .map(|(&x, &p)| (x, p / p_a))
                    .collect();
            (v.branch, pts)
        })
        .collect();
    let lowest = along
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .fold(1.0_f64, f64::min);
    let lo = lowest.min(FFR_CUTOFF - 0.05);
    let fig_err = |e: crate::study::output::StudyOutputError| io(dir, e.to_string());
    let tree = tree_figure(
        "tree",
        "Hyperaemic P / P_a along the tree (1D network), FFR per lesion (2D)",
        c,
        &along,
        lo,
        1.0,
        "P / P_a in hyperaemia",
        Some(FFR_CUTOFF),
        &run.lesions,
    )
    .map_err(fig_err)?;
    let tree_png = tree.png().map_err(fig_err)?;
    put("tree.svg", tree.svg.as_bytes())?;
    put("tree.png", &tree_png)?;
    let mut pressure_pngs = Vec::new();
    for l in &run.lesions {
        let Some(v) = run.pressures.iter().find(|v| v.branch == l.branch) else {
            continue;
        };
        let s_mm: Vec<f64> = v.x.iter().map(|x| x / MM_M).collect();
        let fig = pressure_figure(
            &format!("pressure_{}", l.id),
            &format!("{}: mean pressure along {} (1D network)", l.id, l.vessel),
            &s_mm,
            &[
                ("rest", v.rest_mmhg.clone()),
                ("hyperaemia", v.hyperaemia_mmhg.clone()),
            ],
            l.span_mm,
            &l.id,
        )
        .map_err(fig_err)?;
        let png = fig.png().map_err(fig_err)?;
        put(&format!("pressure_{}.svg", l.id), fig.svg.as_bytes())?;
        put(&format!("pressure_{}.png", l.id), &png)?;
        pressure_pngs.push((l.id.clone(), png));
    }
    put(
        "report.html",
        report_html(summary, &tree_png, &pressure_pngs).as_bytes(),
    )?;
    Ok(files)
}
