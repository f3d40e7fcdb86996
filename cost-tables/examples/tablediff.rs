//! Compares two cost tables of the same grid: the largest value difference over nodes
//! reachable in both, and how many nodes differ in reachability.
//! `cargo run --release -p cost-tables --example tablediff -- A.mat B.mat`
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(args.len() == 2, "usage: tablediff A.mat B.mat");
    let a = automaton::CostTable::load(std::path::Path::new(&args[0]))?;
    let b = automaton::CostTable::load(std::path::Path::new(&args[1]))?;
    anyhow::ensure!(a.values.len() == b.values.len(), "different grids");
    let lim = automaton::grid::UNREACHABLE_ABOVE;
    let (mut worst, mut sum, mut n, mut reach_differs, mut same_action) =
        (0f32, 0f64, 0u64, 0u64, 0u64);
    for (i, (&x, &y)) in a.values.iter().zip(&b.values).enumerate() {
        if (x < lim) != (y < lim) {
            reach_differs += 1;
        } else if x < lim {
            worst = worst.max((x - y).abs());
            sum += (x - y).abs() as f64;
            n += 1;
        }
        same_action += u64::from(a.actions[i] == b.actions[i]);
    }
    println!(
        "nodes {} reachable {n} reachability differs {reach_differs} max |diff| {worst:.3e} s mean {:.3e} s same action {:.4}",
        a.values.len(),
        sum / n.max(1) as f64,
        same_action as f64 / a.values.len() as f64
    );
    Ok(())
}
