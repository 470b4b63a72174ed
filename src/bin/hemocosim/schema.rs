//! `hemocosim schema`: the wire contract's JSON Schemas, for users writing their own participant
//! (a heart model, a plotting client) or checking recorded MCAP files.

use anyhow::{Context, Result};
use hemocosim::msgs;
use std::path::PathBuf;

/// Arguments of `hemocosim schema`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Write one `<TypeName>.schema.json` per message type into this folder instead of printing
    /// a single JSON document to stdout.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Prints or writes the schemas.
pub fn run(args: Args) -> Result<()> {
    let all = msgs::all_schemas();
    match args.out {
        None => {
            let mut doc = serde_json::Map::new();
            doc.insert("schema_version".into(), msgs::SCHEMA_VERSION.into());
            let mut types = serde_json::Map::new();
            for (name, topic, schema) in all {
                types.insert(
                    name.into(),
                    serde_json::json!({ "topic": topic.name(), "schema": schema }),
                );
            }
            doc.insert("types".into(), types.into());
            println!("{}", serde_json::to_string_pretty(&doc)?);
        }
        Some(dir) => {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create output folder {}", dir.display()))?;
            for (name, _, schema) in all {
                let file = dir.join(format!("{}.schema.json", name.replace("::", ".")));
                std::fs::write(&file, serde_json::to_string_pretty(&schema)?)
                    .with_context(|| format!("cannot write {}", file.display()))?;
                tracing::info!("wrote {}", file.display());
            }
        }
    }
    Ok(())
}
