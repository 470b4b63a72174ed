//! Recording and replay (`hemocosim::record`, `hemocosim replay`): the MCAP recorder and reader,
//! republishing and exporting a recording, and `replay --drive`.
//!
//! One test binary, a module per file: `cargo test --test record [FILTER]`, e.g. the filter
//! `replay_drive::` for one file's tests.

#[path = "../common/mod.rs"]
mod common;

mod recorder;
mod replay;
mod replay_drive;

use hemocosim::msgs::SCHEMA_VERSION;
use hemocosim::record::META_RUN;
use std::collections::BTreeMap;
use std::path::Path;

/// Writes at `path` an MCAP file that holds only the run metadata of a recording made by a build
/// of another wire schema version (`SCHEMA_VERSION + 1`), with the run id `run_id` if given.
fn write_foreign_schema_mcap(path: &Path, run_id: Option<&str>) {
    let mut metadata = BTreeMap::from([(
        "schema_version".to_string(),
        (SCHEMA_VERSION + 1).to_string(),
    )]);
    if let Some(id) = run_id {
        metadata.insert("run_id".to_string(), id.to_string());
    }
    let file = std::fs::File::create(path).expect("create");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(file)).expect("writer");
    w.write_metadata(&mcap::records::Metadata {
        name: META_RUN.into(),
        metadata,
    })
    .expect("metadata");
    w.finish().expect("finish");
}
