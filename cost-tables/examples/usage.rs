//! Which maneuvers a library's tables use (issue 24): for each table, how many nodes start
//! each maneuver (now or after coasting), and the maneuvers no node of any table starts.
//! A maneuver no table starts is never flown by the policy, so characterizing it buys
//! nothing for this vehicle.
//! `cargo run --release -p cost-tables --example usage -- LIBRARY TABLE.mat [TABLE.mat ...]`
//! (LIBRARY: `envelope`, `paper`, `ardupilot-heli` or a file; the tables must be the
//! library's).
use automaton::model::Model;
use automaton::table::NodeAction;
use automaton::CostTable;
use std::collections::BTreeMap;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 2,
        "usage: usage LIBRARY TABLE.mat [TABLE.mat ...]"
    );
    let lib_arg: cost_tables::defaults::LibraryArg = args[0].parse().map_err(anyhow::Error::msg)?;
    let lib = lib_arg.load()?;
    let mut used: BTreeMap<u32, u64> = lib.maneuvers.iter().map(|m| (m.id, 0)).collect();
    for path in &args[1..] {
        let table = CostTable::load_for(std::path::Path::new(path), &lib)?;
        let model = Model::new(&lib, table.header.policy);
        let per_trim = table.header.grid.slab();
        let mut n = 0u64;
        for (i, &a) in table.actions.iter().enumerate() {
            let Some(a) = NodeAction::unpack(a) else {
                continue;
            };
            let q = i / per_trim;
            let p = model.outgoing[q][a.maneuver_pos];
            *used
                .get_mut(&model.maneuvers[p].id)
                .expect("library maneuver") += 1;
            n += 1;
        }
        println!("{path}: {n} nodes with an action");
    }
    let unused: Vec<&automaton::library::Maneuver> =
        lib.maneuvers.iter().filter(|m| used[&m.id] == 0).collect();
    println!(
        "{} of {} maneuvers started by no node ({:.1} s of their {:.1} s of duration):",
        unused.len(),
        lib.maneuvers.len(),
        unused.iter().map(|m| m.duration).sum::<f64>(),
        lib.maneuvers.iter().map(|m| m.duration).sum::<f64>()
    );
    for m in &unused {
        println!("  {:>4} {}", m.id, m.description);
    }
    let ids: Vec<String> = unused.iter().map(|m| m.id.to_string()).collect();
    println!("unused ids: {}", ids.join(","));
    Ok(())
}
