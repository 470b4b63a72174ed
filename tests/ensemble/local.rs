//! Ensembles run locally: bad files, the study pipeline reproduced, resume, failed and missing
//! tasks, the Saltelli design's outputs.

use hemocosim::study::output::{Geometry, Rheology, SeverityKind, StudyCase};
use hemocosim::study::{run_study, Study};

use crate::common::{self, hemocosim, read_json};
use crate::{ensemble_file, COARSE};

/// The study's one case at 45 % diameter, Newtonian, smooth, with the study sections
/// `settings`, run by `run_study` into `dir`.
fn study_case(settings: &str, dir: &std::path::Path) -> StudyCase {
    let mut study: Study = toml::from_str(settings).unwrap();
    study.severities = Some(vec![0.45]);
    study.severity_kind = Some(SeverityKind::Diameter);
    study.rheologies = vec![Rheology::Newtonian.name().into()];
    study.geometries = vec![Geometry::Smooth.name().into()];
    run_study(&study, dir, 1, |_| {}).unwrap().cases.remove(0)
}

const TWO_INPUTS: &str = r#"
severity_kind = "diameter"

[sampling]
method = "sobol"
samples = 4
seed = 3

[parameters.severity]
distribution = "uniform"
min = 0.3
max = 0.5

[parameters.viscosity_scale]
distribution = "log-normal"
median = 1.0
sigma = 0.1
min = 0.8
max = 1.25
"#;

/// Each bad ensemble file is one error naming the field and its constraint, a non-zero exit,
/// and no plan written.
#[test]
fn bad_ensemble_files_are_one_clear_error_each() {
    let dir = common::tmp_dir("bad");
    std::fs::write(dir.join("cohort.csv"), "id,severity,stiffness\np1,0.5,2\n").unwrap();
    let cases: [(&str, &str, &[&str]); 9] = [
        (
            "unknown parameter",
            "severity_kind = \"area\"\n[sampling]\nmethod = \"lhs\"\nsamples = 4\n\
             [parameters.heart_rate]\ndistribution = \"uniform\"\nmin = 50\nmax = 80\n",
            &["parameters.heart_rate", "a model input", "heart_rate_bpm"],
        ),
        (
            "empty range",
            "severity_kind = \"area\"\n[sampling]\nmethod = \"lhs\"\nsamples = 4\n\
             [parameters.severity]\ndistribution = \"uniform\"\nmin = 0.5\nmax = 0.5\n",
            &["parameters.severity.max", "greater than"],
        ),
        (
            "negative sd",
            "severity_kind = \"area\"\n[fixed]\nseverity = 0.5\n[sampling]\nmethod = \"lhs\"\n\
             samples = 4\n[parameters.hyperaemia_factor]\ndistribution = \"normal\"\nmean = 4\n\
             sd = -1\nmin = 2\nmax = 6\n",
            &["parameters.hyperaemia_factor.sd", "positive", "-1"],
        ),
        (
            "cohort column that maps to nothing",
            "severity_kind = \"area\"\n[cohort]\nfile = \"cohort.csv\"\n",
            &["cohort.csv", "line 1", "`stiffness` maps to no model input"],
        ),
        (
            "unbounded distribution for a bounded input",
            "severity_kind = \"area\"\n[sampling]\nmethod = \"lhs\"\nsamples = 4\n\
             [parameters.severity]\ndistribution = \"normal\"\nmean = 0.5\nsd = 0.1\n",
            &[
                "parameters.severity",
                "truncate it with min and max",
                "in (0, 0.95]",
            ],
        ),
        (
            "no severity",
            "severity_kind = \"area\"\n[sampling]\nmethod = \"lhs\"\nsamples = 4\n\
             [parameters.hyperaemia_factor]\ndistribution = \"uniform\"\nmin = 3\nmax = 5\n",
            &["severity", "it has no default"],
        ),
        (
            "an input set in a study section",
            "severity_kind = \"area\"\n[fixed]\nseverity = 0.5\n[sampling]\nmethod = \"lhs\"\n\
             samples = 4\n[parameters.hyperaemia_factor]\ndistribution = \"uniform\"\nmin = 3\n\
             max = 5\n[lesion2d]\nprobe_d = 10\n",
            &["lesion2d.probe_d", "the input `probe_d`"],
        ),
        (
            "severity kind missing",
            "[sampling]\nmethod = \"lhs\"\nsamples = 4\n",
            &["severity_kind"],
        ),
        (
            "systolic below diastolic in a sample",
            "severity_kind = \"area\"\n[fixed]\nseverity = 0.5\ndiastolic_pressure_mmhg = 100\n\
             [sampling]\nmethod = \"lhs\"\nsamples = 4\n[parameters.systolic_pressure_mmhg]\n\
             distribution = \"uniform\"\nmin = 90\nmax = 130\n",
            &["systolic_pressure_mmhg", "≥ diastolic_pressure_mmhg"],
        ),
    ];
    for (what, body, needles) in cases {
        let file = dir.join("e.toml");
        std::fs::write(&file, body).unwrap();
        let out_dir = dir.join("out");
        let out = hemocosim([
            "ensemble".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out_dir.as_os_str(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{what}: accepted");
        assert_eq!(err.matches("error:").count(), 1, "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: `{n}` not in: {err}");
        }
        assert!(
            !out_dir.join("ensemble.json").exists(),
            "{what}: a plan was written"
        );
    }
}

/// A cohort row at every default input gives the study pipeline's own case bit for bit
/// (`run_study` on the same severity and settings: an independent path through the same
/// solvers), and the ensemble's outputs follow from its inputs.
#[test]
fn cohort_row_at_the_defaults_is_the_study_case() {
    let dir = common::tmp_dir("cohort");
    std::fs::write(
        dir.join("patients.csv"),
        "id,severity,hyperaemia_factor,viscosity_scale\nbase,0.45,4,1\nthick,0.45,4,1.3\nmild-hyperaemia,0.45,2.5,1\n",
    )
    .unwrap();
    let file = ensemble_file(
        &dir,
        "e.toml",
        "severity_kind = \"diameter\"\n[cohort]\nfile = \"patients.csv\"\n",
    );
    let out_dir = dir.join("out");
    crate::run_ensemble(&file, &out_dir);
    let task = |id: &str| read_json(out_dir.join(format!("tasks/{id}.json")));
    let o = |id: &str, k: &str| task(id)["outputs"][k].as_f64().unwrap();

    let case = &study_case(COARSE, &dir.join("study"));
    assert_eq!(o("0000", "ffr"), case.ffr, "FFR");
    assert_eq!(o("0000", "ifr"), case.ifr, "iFR");
    assert_eq!(o("0000", "dp_mean_mmhg"), case.dp_mean_mmhg);
    // thicker blood: a larger resting drop; a weaker hyperaemia: a smaller CFR, a higher FFR
    assert!(o("0001", "dp_rest_mmhg") > 1.1 * o("0000", "dp_rest_mmhg"));
    assert!(o("0002", "cfr") < o("0000", "cfr"));
    assert!(o("0002", "ffr") > o("0000", "ffr"));
    let csv = std::fs::read_to_string(out_dir.join("samples.csv")).unwrap();
    assert!(
        csv.lines().nth(2).unwrap().starts_with("0001,thick,,"),
        "{csv}"
    );
}

/// A rerun resumes every finished task; a task whose result is lost is reported missing by
/// `collect` (exit status 3) and run again by the next run, to the same numbers.
#[test]
fn rerun_resumes_and_collect_reports_missing_tasks() {
    let dir = common::tmp_dir("resume");
    let file = ensemble_file(&dir, "e.toml", TWO_INPUTS);
    let out_dir = dir.join("out");
    let run = || {
        hemocosim([
            "ensemble".as_ref(),
            file.as_os_str(),
            "--out".as_ref(),
            out_dir.as_os_str(),
            "--jobs".as_ref(),
            "2".as_ref(),
        ])
    };
    let first = run();
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = crate::samples_without_wall(&out_dir);
    let summary = read_json(out_dir.join("summary.json"));
    assert_eq!(summary["finished"], 4);
    assert!(summary["p_ffr_positive"].is_number());
    for f in ["ffr_distribution.png", "ifr_distribution.png"] {
        assert!(out_dir.join(f).exists(), "{f}");
    }
    let again = run();
    assert!(String::from_utf8_lossy(&again.stderr).contains("0 to run, 4 resumed"));

    std::fs::remove_file(out_dir.join("tasks/0002.json")).unwrap();
    let c = hemocosim(["ensemble".as_ref(), "collect".as_ref(), out_dir.as_os_str()]);
    assert_eq!(c.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&c.stderr).contains("missing: 0002"));
    let t = hemocosim([
        "ensemble".as_ref(),
        "task".as_ref(),
        out_dir.as_os_str(),
        "2".as_ref(),
    ]);
    assert!(t.status.success(), "{}", String::from_utf8_lossy(&t.stderr));
    let c = hemocosim(["ensemble".as_ref(), "collect".as_ref(), out_dir.as_os_str()]);
    assert!(c.status.success());
    assert_eq!(crate::samples_without_wall(&out_dir), before);

    // the same directory refuses another ensemble
    let other = ensemble_file(
        &dir,
        "other.toml",
        &TWO_INPUTS.replace("seed = 3", "seed = 4"),
    );
    let o = hemocosim([
        "ensemble".as_ref(),
        other.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds another ensemble's plan"));
}

/// The Saltelli design runs N (k + 2) tasks in its block order and gives first- and
/// total-order indices of every output for every varied input, with the figure (the
/// estimators themselves are checked against Ishigami and SALib in `tests/clinical`).
#[test]
fn saltelli_design_gives_indices_and_figures() {
    let dir = common::tmp_dir("saltelli");
    let body = TWO_INPUTS
        .replace("method = \"sobol\"", "method = \"saltelli\"")
        .replace("samples = 4", "samples = 2\nbootstrap = 50");
    let file = ensemble_file(&dir, "e.toml", &body);
    let out_dir = dir.join("out");
    crate::run_ensemble(&file, &out_dir);
    let s = read_json(out_dir.join("summary.json"));
    assert_eq!(s["tasks"], 8, "N (k + 2) runs");
    let ffr = s["sobol"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x[0] == "ffr")
        .unwrap();
    let inputs: Vec<&str> = ffr[1]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["input"].as_str().unwrap())
        .collect();
    assert_eq!(inputs, ["severity", "viscosity_scale"]);
    assert!(out_dir.join("sobol.png").exists());
    let csv = std::fs::read_to_string(out_dir.join("samples.csv")).unwrap();
    let blocks: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap())
        .collect();
    assert_eq!(blocks, ["A", "A", "AB1", "AB1", "AB2", "AB2", "B", "B"]);
}

/// Two-way (`[coupled] enabled = true`): a cohort row at the default inputs gives the coupled
/// study's case (`run_study` with `coupled.enabled`, the built-in network by name) bit for
/// bit, although the ensemble hands the co-simulation its network as a file; a thicker blood
/// raises the resting ΔP. The recordings do not stay behind: one result file per task.
#[test]
fn coupled_cohort_row_at_the_defaults_is_the_coupled_study_case() {
    let dir = common::tmp_dir("coupled");
    std::fs::write(
        dir.join("patients.csv"),
        "severity,viscosity_scale\n0.45,1\n0.45,1.3\n",
    )
    .unwrap();
    let settings = "[lesion2d]\nmesh = \"uniform\"\nmesh_level = 0\n\
                    [coupled]\nenabled = true\n[coupled.run]\ncycles = 2\nwarmup_cycles = 1\n";
    let file = dir.join("e.toml");
    std::fs::write(
        &file,
        format!("severity_kind = \"diameter\"\n[cohort]\nfile = \"patients.csv\"\n{settings}"),
    )
    .unwrap();
    let out_dir = dir.join("out");
    crate::run_ensemble(&file, &out_dir);
    let o = |id: &str, k: &str| {
        read_json(out_dir.join(format!("tasks/{id}.json")))["outputs"][k]
            .as_f64()
            .unwrap()
    };
    let case = &study_case(settings, &dir.join("study"));
    assert_eq!(o("0000", "ffr"), case.ffr, "FFR");
    assert_eq!(o("0000", "ifr"), case.ifr, "iFR");
    assert_eq!(o("0000", "dp_mean_mmhg"), case.dp_mean_mmhg);
    assert!(o("0001", "dp_rest_mmhg") > 1.1 * o("0000", "dp_rest_mmhg"));
    let files: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(!files.iter().any(|f| f == "coupled"), "{files:?}");
}
