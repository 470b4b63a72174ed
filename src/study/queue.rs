//! The resumable job queue: saved results whose inputs still match are reused, the rest run on scoped threads pulling from one queue.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use serde::{Deserialize, Serialize};

use super::*;

pub(super) fn read_saved<T: for<'de> Deserialize<'de>>(path: &Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

pub(super) fn save<T: Serialize>(path: &Path, value: &T) -> Result<(), StudyError> {
    let err = |reason: String| StudyError::Save {
        path: path.into(),
        reason,
    };
    let text = serde_json::to_string_pretty(value).map_err(|e| err(e.to_string()))?;
    // Write then rename, so an interrupted study never leaves a half-written save.
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| err(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

/// A saved job: its inputs and their hash.
pub(super) trait Saved<I> {
    fn saved_inputs(&self) -> (&str, &I);
}

impl Saved<Network1dInputs> for Network1dRecord {
    fn saved_inputs(&self) -> (&str, &Network1dInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

impl Saved<CaseInputs> for CaseRecord {
    fn saved_inputs(&self) -> (&str, &CaseInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

impl Saved<CoupledCaseInputs> for CoupledCaseRecord {
    fn saved_inputs(&self) -> (&str, &CoupledCaseInputs) {
        (&self.inputs_hash, &self.inputs)
    }
}

/// The saves `dir/<id>.json` of `inputs` whose inputs are unchanged (None: to run).
pub(super) fn load_saved<I, R>(
    dir: &Path,
    inputs: &[I],
    id: impl Fn(&I) -> String,
) -> Vec<Option<R>>
where
    I: Serialize + PartialEq,
    R: Saved<I> + for<'de> Deserialize<'de>,
{
    inputs
        .iter()
        .map(|inp| {
            let saved: Option<R> = read_saved(&dir.join(format!("{}.json", id(inp))));
            saved.filter(|r| {
                let (hash, saved_inp) = r.saved_inputs();
                hash == inputs_hash(inp) && saved_inp == inp
            })
        })
        .collect()
}

/// Indices of the jobs still to run.
pub(super) fn todo<R>(done: &[Option<R>]) -> Vec<usize> {
    (0..done.len()).filter(|&i| done[i].is_none()).collect()
}

/// Runs the jobs `todo` of `inputs` on `threads` workers; each result is saved at once to
/// `dir/<id>.json`, reported to `on_done` and put in `done`. Returns the ids run.
#[allow(clippy::too_many_arguments)]
pub(super) fn run_saved<I: Sync, R: Send + Serialize>(
    todo: &[usize],
    inputs: &[I],
    threads: usize,
    dir: &Path,
    id: impl Fn(&I) -> String,
    work: impl Fn(&I) -> Result<R, StudyError> + Sync,
    mut on_done: impl FnMut(&str, &R),
    done: &mut [Option<R>],
) -> Result<Vec<String>, StudyError> {
    let mut ran = Vec::new();
    run_queue(
        todo,
        threads,
        |&i| work(&inputs[i]),
        |k, rec| {
            let i = todo[k];
            let id = id(&inputs[i]);
            save(&dir.join(format!("{id}.json")), &rec)?;
            on_done(&id, &rec);
            ran.push(id);
            done[i] = Some(rec);
            Ok(())
        },
    )?;
    Ok(ran)
}

/// Runs `jobs` closures on `threads` scoped workers pulling from a shared index; results come
/// back to `on_done` on the calling thread. Stops handing out jobs after the first error.
pub(super) fn run_queue<J: Sync, R: Send>(
    jobs: &[J],
    threads: usize,
    work: impl Fn(&J) -> Result<R, StudyError> + Sync,
    mut on_done: impl FnMut(usize, R) -> Result<(), StudyError>,
) -> Result<(), StudyError> {
    if jobs.is_empty() {
        return Ok(());
    }
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Result<R, StudyError>)>();
    std::thread::scope(|s| {
        let mut handles = Vec::new();
        for _ in 0..threads.clamp(1, jobs.len()) {
            let tx = tx.clone();
            let (next, stop, work) = (&next, &stop, &work);
            handles.push(s.spawn(move || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() {
                    break;
                }
                let r = work(&jobs[i]);
                if r.is_err() {
                    stop.store(true, Ordering::Relaxed);
                }
                if tx.send((i, r)).is_err() {
                    break;
                }
            }));
        }
        drop(tx);
        let mut first_err = None;
        for (i, r) in rx {
            let r = r.and_then(|v| on_done(i, v));
            if let Err(e) = r {
                stop.store(true, Ordering::Relaxed);
                first_err.get_or_insert(e);
            }
        }
        for h in handles {
            if let Err(p) = h.join() {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                first_err.get_or_insert(StudyError::Panic(msg));
            }
        }
        first_err.map_or(Ok(()), Err)
    })
}
