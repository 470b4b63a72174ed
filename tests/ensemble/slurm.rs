//! The same ensemble on a real Slurm: a single-node cluster on localhost started by the test
//! (`tools/slurm/one-node.sh`: slurmctld and slurmd with a generated `slurm.conf`, munge).
//!
//! Needs root and Debian's `slurm-wlm` and `munge` (`tools/test` installs them and sets
//! `HEMOCOSIM_REQUIRE_SLURM=1`, which turns a machine that cannot run the cluster into a
//! failure instead of a skip).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::{self, EXE};
use crate::{ensemble_file, samples_without_wall};

const EIGHT_TASKS: &str = r#"
severity_kind = "diameter"

[sampling]
method = "sobol"
samples = 8
seed = 11

[parameters.severity]
distribution = "uniform"
min = 0.3
max = 0.5

[parameters.hyperaemia_factor]
distribution = "normal"
mean = 4.0
sd = 0.6
min = 2.5
max = 5.5

[parameters.heart_rate_bpm]
distribution = "uniform"
min = 55
max = 90
"#;

/// A one-node cluster, stopped when dropped.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    /// Starts the cluster, or None (with the reason on stderr) when this machine cannot run one
    /// and `HEMOCOSIM_REQUIRE_SLURM` is not set.
    fn start(dir: &Path) -> Option<Cluster> {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/slurm/one-node.sh");
        let out = Command::new("bash")
            .arg(script)
            .arg("start")
            .arg(dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(0) => {}
            Some(2) if std::env::var_os("HEMOCOSIM_REQUIRE_SLURM").is_none() => {
                eprintln!("skipping the Slurm test: {err}");
                return None;
            }
            _ => panic!("the one-node Slurm did not start: {err}"),
        }
        let env = std::fs::read_to_string(dir.join("env")).unwrap();
        let conf = env
            .lines()
            .find_map(|l| l.strip_prefix("export SLURM_CONF="))
            .expect("DIR/env sets SLURM_CONF")
            .trim_matches(|c| c == '"' || c == '\'')
            .to_owned();
        Some(Cluster {
            dir: dir.into(),
            conf,
        })
    }

    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn hemocosim(&self, args: &[&std::ffi::OsStr]) -> Output {
        self.cmd(EXE).args(args).output().unwrap()
    }

    /// The states of job `id`'s elements (`scontrol show job -o`: one line per element).
    fn states(&self, id: &str) -> Vec<(Option<String>, String)> {
        let out = self
            .cmd("scontrol")
            .args(["show", "job", "-o", id])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| {
                let field = |k: &str| {
                    l.split_whitespace()
                        .find_map(|w| w.strip_prefix(k))
                        .map(str::to_owned)
                };
                (
                    field("ArrayTaskId="),
                    field("JobState=").unwrap_or_default(),
                )
            })
            .collect()
    }

    /// Waits until every element of job `id` has ended; its final states.
    fn wait(&self, id: &str, limit: Duration) -> Vec<String> {
        let t0 = Instant::now();
        loop {
            let s = self.states(id);
            let live = ["PENDING", "RUNNING", "CONFIGURING", "COMPLETING"];
            if !s.is_empty() && s.iter().all(|(_, st)| !live.contains(&st.as_str())) {
                return s.into_iter().map(|(_, st)| st).collect();
            }
            assert!(
                t0.elapsed() < limit,
                "job {id} still running after {limit:?}: {s:?}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tools/slurm/one-node.sh");
        let _ = Command::new("bash")
            .arg(script)
            .arg("stop")
            .arg(&self.dir)
            .status();
    }
}

/// The two job ids `submit` / `collect --resubmit` printed.
fn job_ids(out: &Output) -> (String, String) {
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = text
        .lines()
        .find(|l| l.starts_with("submitted array job"))
        .unwrap_or_else(|| panic!("no submission in: {text}"));
    let w: Vec<&str> = line.split_whitespace().collect();
    (w[3].to_owned(), w.last().unwrap().to_string())
}

/// An array of 8 tasks (2 at a time) and its collect job give `samples.csv` equal, bit for
/// bit, to the local run's; one result file per task; an element of four tasks cancelled
/// mid-run leaves its unfinished tasks missing, `collect` reports exactly those, and `collect
/// --resubmit --slurm` runs only them, to the same numbers.
#[test]
fn array_job_equals_local_run_and_resubmits_a_killed_task() {
    let dir = common::tmp_dir("slurm");
    let file = ensemble_file(&dir, "e.toml", EIGHT_TASKS);
    let Some(cluster) = Cluster::start(&dir.join("cluster")) else {
        return;
    };
    let local = dir.join("local");
    let l = cluster.hemocosim(&[
        "-q".as_ref(),
        "ensemble".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        local.as_os_str(),
        "--jobs".as_ref(),
        "2".as_ref(),
    ]);
    assert!(l.status.success(), "{}", String::from_utf8_lossy(&l.stderr));
    let reference = samples_without_wall(&local);
    let limit = Duration::from_secs(600);

    // 1. the whole array, then collect
    let remote = dir.join("remote");
    let s = cluster.hemocosim(&[
        "ensemble".as_ref(),
        "submit".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        remote.as_os_str(),
        "--slurm".as_ref(),
        "--max-running".as_ref(),
        "2".as_ref(),
    ]);
    let (array, collect) = job_ids(&s);
    assert!(String::from_utf8_lossy(&s.stdout).contains("--array=0-7%2"));
    let states = cluster.wait(&array, limit);
    assert_eq!(states, vec!["COMPLETED"; 8], "array {array}");
    assert_eq!(cluster.wait(&collect, limit), ["COMPLETED"], "collect job");
    assert_eq!(samples_without_wall(&remote), reference);
    let results = std::fs::read_dir(remote.join("tasks")).unwrap().count();
    assert_eq!(results, 8, "one result file per task");
    println!("array {array}: 8 tasks COMPLETED, collect {collect} COMPLETED, samples.csv equal");

    // 2. an element cancelled while it runs: four tasks per element (about 8 s of work), so
    // the cancel lands inside the element however late its start is seen
    let killed = dir.join("killed");
    let s = cluster.hemocosim(&[
        "ensemble".as_ref(),
        "submit".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        killed.as_os_str(),
        "--slurm".as_ref(),
        "--max-running".as_ref(),
        "1".as_ref(),
        "--tasks-per-element".as_ref(),
        "4".as_ref(),
    ]);
    let (array, collect) = job_ids(&s);
    assert!(String::from_utf8_lossy(&s.stdout).contains("--array=0-1%1"));
    let t0 = Instant::now();
    loop {
        let s = cluster.states(&array);
        if s.iter()
            .any(|(t, st)| t.as_deref() == Some("0") && st == "RUNNING")
        {
            break;
        }
        assert!(t0.elapsed() < limit, "element 0 never ran: {s:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
    let c = cluster
        .cmd("scancel")
        .arg(format!("{array}_0"))
        .status()
        .unwrap();
    assert!(c.success());
    let states = cluster.wait(&array, limit);
    assert_eq!(
        states.iter().filter(|s| *s == "CANCELLED").count(),
        1,
        "{states:?}"
    );
    let missing: Vec<usize> = (0..8)
        .filter(|i| !killed.join(format!("tasks/{i:04}.json")).exists())
        .collect();
    assert!(
        !missing.is_empty() && missing.iter().all(|&i| i < 4),
        "the cancelled element's unfinished tasks, none of the other's: {missing:?}"
    );
    // the collect job ran after the array (afterany) and found tasks missing: exit 3
    assert_eq!(cluster.wait(&collect, limit), ["FAILED"], "collect job");
    let c = cluster.hemocosim(&["ensemble".as_ref(), "collect".as_ref(), killed.as_os_str()]);
    assert_eq!(c.status.code(), Some(3));
    let err = String::from_utf8_lossy(&c.stderr);
    let ids: Vec<String> = missing.iter().map(|i| format!("{i:04}")).collect();
    assert!(
        err.contains(&format!("{} of 8 tasks unfinished", missing.len()))
            && err.contains(&format!("missing: {}", ids.join(" "))),
        "{err}"
    );
    println!(
        "array {array}: element 0 CANCELLED mid-run; collect: {}",
        err.trim()
    );

    let r = cluster.hemocosim(&[
        "ensemble".as_ref(),
        "collect".as_ref(),
        killed.as_os_str(),
        "--resubmit".as_ref(),
        "--slurm".as_ref(),
    ]);
    let (array, collect) = job_ids(&r);
    let spec = hemocosim::study::ensemble::slurm::array_ranges(&missing);
    assert!(String::from_utf8_lossy(&r.stdout).contains(&format!("--array={spec}%16")));
    assert_eq!(
        cluster.wait(&array, limit),
        vec!["COMPLETED"; missing.len()]
    );
    assert_eq!(cluster.wait(&collect, limit), ["COMPLETED"]);
    assert_eq!(samples_without_wall(&killed), reference);
    println!(
        "resubmitted array {array} (tasks {spec}) COMPLETED; samples.csv equal to the local run"
    );
}
