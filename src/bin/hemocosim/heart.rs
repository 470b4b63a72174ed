//! `hemocosim heart`: the lumped heart against a three-element Windkessel, run to periodic state.

use anyhow::{Context, Result};
use hemocosim::heart::{run_to_periodic, HeartScenario};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `hemocosim heart`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML) with optional `[heart]`, `[windkessel]` and `[run]` tables, all SI;
    /// without it the literature defaults are used (75 bpm, ~120/80 mmHg, ~5 L/min).
    #[arg(value_name = "SCENARIO.toml", conflicts_with = "couple")]
    heart_scenario: Option<PathBuf>,

    /// Maximum number of beats (overrides `run.max_beats`); the run stops earlier once periodic.
    #[arg(long, value_name = "N")]
    beats: Option<u32>,

    /// Output folder for `summary.json` and `waveforms.csv` (last beat).
    #[arg(long, value_name = "DIR", default_value = "heart-out")]
    out: PathBuf,

    /// Coupled mode (`--couple RUN_ID`): be the heart participant of that run, coupled to the 1D
    /// network's inlet every 1D step (its scenario needs `[inlet] kind = "heart"` and
    /// `process = true`; the heart is its `[inlet.heart]`, started at `[inlet.coupling]
    /// initial_volume`). The messages are documented in docs/heart-protocol.md.
    #[command(flatten)]
    couple: crate::cosim::CoupleArgs,
}

/// One line for a TOML error: where (line and its text) and what.
fn toml_error(text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(span) => {
            let line_no = text[..span.start.min(text.len())].matches('\n').count() + 1;
            let line = text.lines().nth(line_no - 1).unwrap_or("").trim();
            format!("line {line_no} `{line}`: {}", e.message().trim())
        }
        None => e.message().trim().to_owned(),
    }
}

/// Runs the scenario and writes the outputs.
pub fn run(args: Args) -> Result<()> {
    if args.couple.couple.is_some() {
        return crate::cosim::heart(&args.couple);
    }
    let mut sc: HeartScenario = match &args.heart_scenario {
        None => HeartScenario::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read scenario {}", p.display()))?;
            toml::from_str(&text)
                .map_err(|e| anyhow::anyhow!("{}", toml_error(&text, &e)))
                .with_context(|| format!("invalid scenario {}", p.display()))?
        }
    };
    if let Some(n) = args.beats {
        sc.run.max_beats = n;
    }
    let run = run_to_periodic(&sc)?;
    let s = &run.summary;
    if !s.converged {
        tracing::warn!(
            "not periodic after {} beats (last change {:.2e} > tolerance {:.0e})",
            s.beats,
            s.periodicity_change,
            sc.run.tolerance
        );
    }
    tracing::info!(
        "aortic {:.1}/{:.1} mmHg, SV {:.1} mL, CO {:.2} L/min after {} beats",
        s.aortic_systolic_mmhg,
        s.aortic_diastolic_mmhg,
        s.stroke_volume_ml,
        s.cardiac_output_l_min,
        s.beats
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output folder {}", args.out.display()))?;
    let file = args.out.join("summary.json");
    std::fs::write(&file, serde_json::to_string_pretty(s)? + "\n")
        .with_context(|| format!("cannot write {}", file.display()))?;
    let file = args.out.join("waveforms.csv");
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&file).with_context(|| format!("cannot write {}", file.display()))?,
    );
    writeln!(
        w,
        "time_s,lv_pressure_pa,aortic_pressure_pa,lv_volume_m3,aortic_flow_m3_s,mitral_flow_m3_s,elastance_pa_m3"
    )?;
    for x in &run.waveforms {
        writeln!(
            w,
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            x.time_s,
            x.lv_pressure_pa,
            x.aortic_pressure_pa,
            x.lv_volume_m3,
            x.aortic_flow_m3_s,
            x.mitral_flow_m3_s,
            x.elastance_pa_m3
        )?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(())
}
