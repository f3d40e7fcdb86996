//! `eval --mavlink K`: seeds of the paper scenario flown through the real MAVLink path and
//! compared with the in-process flights.

use super::*;

/// One flight of the MAVLink sample: `ma-agent fly` against its bundled `xcell-sim`.
#[derive(Clone, Debug)]
pub struct MavlinkFlight {
    pub seed: u64,
    pub policy: String,
    pub reached: bool,
    pub flown_time_s: f64,
    pub final_error_m: f64,
}

/// `eval --mavlink K`: the first `k` seeds of the paper scenario flown through the real
/// MAVLink path: for each seed and table policy, `ma-agent fly` (the binary beside this one) with the
/// bundled `xcell-sim` over loopback TCP at `speedup`, started airborne at 3 m/s north with
/// the seed's wind, turbulence and parameter spread (a `.sim.toml` sidecar), the paper's
/// example mission. Returns the flights; [`mavlink_report`] compares them with the
/// in-process rows of the same seeds.
pub fn mavlink_sample(
    lib: &Library,
    library_path: &Path,
    k: u64,
    speedup: f64,
    work: &Path,
) -> Result<Vec<MavlinkFlight>> {
    // `ma-agent` is installed or built beside `ma-eval`.
    let exe = std::env::current_exe()
        .context("locating ma-eval")?
        .with_file_name(format!("ma-agent{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        exe.is_file(),
        "--mavlink flies `ma-agent fly`: no {} beside ma-eval",
        exe.display()
    );
    // The shipped mission, built in so an installed binary needs no checkout.
    let text = include_str!("../../../missions/paper-example.waypoints");
    std::fs::create_dir_all(work).with_context(|| format!("creating {}", work.display()))?;
    let mut out = Vec::new();
    for case in paper_cases(lib, k) {
        let dir = work.join(format!("seed-{}", case.seed));
        std::fs::create_dir_all(&dir)?;
        let m = dir.join("paper-example.waypoints");
        std::fs::write(&m, text)?;
        let w = case.disturbances.wind_ned_m_s;
        let speed = w[0].hypot(w[1]);
        // The wind blows FROM the opposite of its velocity.
        let from_deg = (-w[1]).atan2(-w[0]).to_degrees().rem_euclid(360.0);
        let side = agent::fly::SimSidecar {
            airborne: Some("0,0,10,0,3".into()),
            seed: Some(case.seed),
            wind: Some(format!("{speed:.4},{from_deg:.2}")),
            gust: Some(case.disturbances.gust_sigma_m_s),
            param_spread: Some(case.disturbances.param_spread),
            speedup: Some(speedup),
            home: None,
            signing: None,
        };
        std::fs::write(
            dir.join("paper-example.sim.toml"),
            toml::to_string(&side).context("writing the sidecar")?,
        )?;
        for policy in ["nominal", "robust"] {
            let o = std::process::Command::new(&exe)
                .args([
                    "fly",
                    m.to_str().context("a UTF-8 path")?,
                    "--policy",
                    policy,
                    "--library",
                    library_path.to_str().context("a UTF-8 library path")?,
                    "--json",
                ])
                .output()
                .context("running ma-agent fly")?;
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).with_context(|| {
                format!(
                    "seed {} {policy}: ma-agent fly printed no summary: {}",
                    case.seed,
                    String::from_utf8_lossy(&o.stderr)
                )
            })?;
            out.push(MavlinkFlight {
                seed: case.seed,
                policy: policy.into(),
                reached: v["reached"].as_bool().unwrap_or(false),
                flown_time_s: v["flight_time_s"].as_f64().unwrap_or(f64::NAN),
                final_error_m: v["final_error_m"].as_f64().unwrap_or(f64::NAN),
            });
            eprintln!(
                "ma-agent eval --mavlink: seed {} {policy}: {:.2} s, error {:.2} m",
                case.seed,
                out.last().map_or(f64::NAN, |f| f.flown_time_s),
                out.last().map_or(f64::NAN, |f| f.final_error_m)
            );
        }
    }
    Ok(out)
}

/// The markdown section comparing the MAVLink sample with the in-process flights of the
/// same seeds: per seed both times, and per policy a two-sided paired Wilcoxon test of
/// "no difference" with the mean difference and its bootstrap interval.
pub fn mavlink_report(flights: &[MavlinkFlight], rows: &[Row], speedup: f64) -> String {
    use crate::stats::{mean_difference_ci, wilcoxon};
    let mut md = format!(
        "\n## The real MAVLink path ({} seeds)\n\nThe first seeds flown again by `ma-agent fly` against the bundled \
         `xcell-sim` over loopback TCP at `--speedup {speedup}` (same wind, turbulence intensity, parameter draw and \
         start; the processes meet on the wall clock, so turbulence and noise samples differ). \
         `ma-agent eval --scenario paper --mavlink K`.\n\n\
         | seed | policy | in-process flown (s) | MAVLink flown (s) | in-process error (m) | MAVLink error (m) |\n|---|---|---|---|---|---|\n",
        flights.len() / 2
    );
    let inproc = |seed: u64, policy: &str| {
        rows.iter()
            .find(|r| r.seed == seed && r.policy == policy && r.mode == "closed_loop")
    };
    for f in flights {
        if let Some(r) = inproc(f.seed, &f.policy) {
            let _ = writeln!(
                md,
                "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |",
                f.seed,
                f.policy,
                r.arrival_time_s,
                f.flown_time_s,
                r.final_error_m,
                f.final_error_m
            );
        }
    }
    md.push_str("\n| policy | reached (MAVLink) | mean MAVLink - in-process (s) [95 % CI] | pairs | two-sided p | verdict |\n|---|---|---|---|---|---|\n");
    for policy in ["nominal", "robust"] {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut reached = 0;
        let mut n = 0;
        for f in flights.iter().filter(|f| f.policy == policy) {
            n += 1;
            reached += usize::from(f.reached);
            if let Some(r) = inproc(f.seed, policy) {
                a.push(f.flown_time_s);
                b.push(r.arrival_time_s);
            }
        }
        let t = wilcoxon(&a, &b);
        let (m, lo, hi) = mean_difference_ci(&a, &b, 2000, 1);
        let p = (2.0 * t.p_less.min(t.p_greater)).min(1.0);
        let verdict = if p < 0.05 {
            "the paths differ"
        } else {
            "no difference shown"
        };
        let _ = writeln!(
            md,
            "| {policy} | {reached}/{n} | {m:+.2} [{lo:+.2}, {hi:+.2}] | {} | {p:.2} | {verdict} |",
            t.n
        );
    }
    md
}
