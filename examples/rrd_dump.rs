//! Prints the content of a `.rrd` recording as text: per entity path (sorted), one line per
//! row with its time points and component values. What differs between two recordings of the
//! same run is left out (chunk, row and store ids, the wall-clock `log_time` timeline, the
//! recording's start time, how the SDK happened to batch rows into chunks, including where a
//! static row lands among the timed ones), so two dumps of
//! the same run are equal line for line.
//!
//! `cargo run --release --example rrd_dump -- run.rrd > run.txt`

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeMap;
use std::io::{BufReader, Write};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: rrd_dump FILE.rrd")?;
    let file = BufReader::new(std::fs::File::open(&path)?);
    let mut rows: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for msg in DecoderApp::decode_lazy(file) {
        let LogMsg::ArrowMsg(store, arrow) = msg? else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow)?;
        let entity = format!("{:?} {}", store.kind(), chunk.entity_path());
        if entity.ends_with("/__properties") {
            continue;
        }
        let mut timelines: Vec<_> = chunk
            .timelines()
            .iter()
            .filter(|(name, _)| name.as_str() != "log_time")
            .collect();
        timelines.sort_by_key(|(name, _)| name.as_str().to_string());
        let mut components: Vec<_> = chunk.components().values().collect();
        components.sort_by_key(|c| c.descriptor.to_string());
        for i in 0..chunk.num_rows() {
            let mut line = String::new();
            for (name, column) in &timelines {
                line += &format!("{name}={} ", column.times_raw()[i]);
            }
            for c in &components {
                let value = format!("{:?}", c.list_array.value(i)).replace(['\n', ' '], "");
                line += &format!("| {} {value} ", c.descriptor);
            }
            rows.entry(entity.clone()).or_default().push(line);
        }
    }
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for (entity, mut lines) in rows {
        // Static rows first: when they reach the file relative to the timed rows depends on
        // how the SDK batched them.
        lines.sort_by_key(|line| !line.starts_with('|'));
        writeln!(out, "{entity} ({} rows)", lines.len())?;
        for line in lines {
            writeln!(out, "  {line}")?;
        }
    }
    Ok(())
}
