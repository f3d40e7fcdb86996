//! How long loading a cached table takes, by stage: `cargo run --release -p cost-tables
//! --example loadtime -- LIB TABLE...` (the file read and checks, then `Policy::new`).
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lib = cost_tables::defaults::load_library(
        Some(&args[0].parse().map_err(anyhow::Error::msg)?),
        cost_tables::defaults::Builtin::Envelope,
    )?;
    for path in &args[1..] {
        let t0 = Instant::now();
        let table = automaton::CostTable::load_for(std::path::Path::new(path), &lib)?;
        let t1 = Instant::now();
        let _p = automaton::Policy::new(table, &lib, 0.05)?;
        let t2 = Instant::now();
        println!(
            "{path}: load {:.0} ms, Policy::new {:.0} ms",
            (t1 - t0).as_secs_f64() * 1e3,
            (t2 - t1).as_secs_f64() * 1e3
        );
    }
    Ok(())
}
