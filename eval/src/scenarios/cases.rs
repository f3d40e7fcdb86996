//! The scenarios' cases: start, goal and disturbances per seed (seeded, so a failing run
//! replays).

use super::Case;
use automaton::plan::Goal;
use automaton::Library;
use simulator::disturbance::DisturbanceConfig;

/// The paper's scenario with `seeds` disturbance draws: start at the origin flying north
/// at 3 m/s (trim 4), goal 5.1 m north, 24.9 m east, radius 0.5 m; wind 0-1 m/s from a
/// random direction, turbulence 0.3 m/s, parameter spread 5 %, RTK-grade sensors.
pub fn paper_cases(lib: &Library, seeds: u64) -> Vec<Case> {
    use rand::{Rng, SeedableRng};
    // The paper's trim 4; found by its commands so that any library with a 3 m/s forward
    // trim (the full-envelope one too) runs the scenario.
    let trim4 = lib
        .trims
        .iter()
        .position(|t| t.u_cmd == 3.0 && t.v_cmd == 0.0 && t.r_cmd == 0.0)
        .expect("the library has forward flight at 3 m/s");
    (1..=seeds)
        .map(|seed| {
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0x6576_616c);
            let w = rng.random::<f64>();
            let from = std::f64::consts::TAU * rng.random::<f64>();
            Case {
                seed,
                start_heading_rad: 0.0,
                start_trim: trim4,
                goal: Goal {
                    north_m: 5.1,
                    east_m: 24.9,
                    radius_m: 0.5,
                },
                disturbances: paper_disturbances(w, from),
            }
        })
        .collect()
}

/// The paper's disturbances: a steady wind of `wind_m_s` blowing from `from_rad` (clockwise
/// from north), 0.3 m/s turbulence and a 5 % parameter spread.
pub fn paper_disturbances(wind_m_s: f64, from_rad: f64) -> DisturbanceConfig {
    DisturbanceConfig {
        wind_ned_m_s: [-wind_m_s * from_rad.cos(), -wind_m_s * from_rad.sin(), 0.0],
        gust_sigma_m_s: 0.3,
        param_spread: 0.05,
    }
}

/// Random goals within 40 m of random starts (trim and heading), the paper's disturbances.
pub fn random_cases(lib: &Library, seeds: u64) -> Vec<Case> {
    use rand::{Rng, SeedableRng};
    (1..=seeds)
        .map(|seed| {
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0x7261_6e64);
            let d = 3.0 + 37.0 * rng.random::<f64>();
            let b = std::f64::consts::TAU * rng.random::<f64>();
            let w = rng.random::<f64>();
            let from = std::f64::consts::TAU * rng.random::<f64>();
            Case {
                seed,
                start_heading_rad: automaton::frame::wrap_pi(
                    std::f64::consts::TAU * rng.random::<f64>(),
                ),
                start_trim: rng.random_range(0..lib.trims.len()),
                goal: Goal {
                    north_m: d * b.cos(),
                    east_m: d * b.sin(),
                    radius_m: 0.5,
                },
                disturbances: paper_disturbances(w, from),
            }
        })
        .collect()
}

/// The paper's example under a steady wind swept from 0 to 5 m/s (from a random direction)
/// with gusts of a fifth of the wind speed, seeds spread evenly over the sweep.
pub fn wind_cases(lib: &Library, seeds: u64) -> Vec<Case> {
    let mut cases = paper_cases(lib, seeds);
    let n = cases.len().max(2) as f64 - 1.0;
    for (i, c) in cases.iter_mut().enumerate() {
        let speed = 5.0 * i as f64 / n;
        let w = c.disturbances.wind_ned_m_s;
        let dir = w[1].atan2(w[0]);
        c.disturbances.wind_ned_m_s = [speed * dir.cos(), speed * dir.sin(), 0.0];
        c.disturbances.gust_sigma_m_s = 0.2 * speed;
    }
    cases
}

/// Target radius of the small-target scenario: the grid's distance step.
pub const SMALL_TARGET_RADIUS_M: f64 = 0.25;
/// Grid range of the small-target tables (the paper's goal is 25.4 m away).
pub const SMALL_TARGET_DMAX_M: f64 = 30.0;

/// The paper's example and disturbances with a target radius of one grid step
/// ([`SMALL_TARGET_RADIUS_M`]), flown with tables built for that radius: the paper's
/// section 3 case where primitive uncertainty is of the order of the grid resolution.
pub fn small_target_cases(lib: &Library, seeds: u64) -> Vec<Case> {
    let mut cases = paper_cases(lib, seeds);
    for c in &mut cases {
        c.goal.radius_m = SMALL_TARGET_RADIUS_M;
    }
    cases
}

/// The cases of a scenario by name.
pub fn cases(scenario: &str, lib: &Library, seeds: u64) -> Option<Vec<Case>> {
    Some(match scenario {
        "paper" => paper_cases(lib, seeds),
        "random" => random_cases(lib, seeds),
        "wind" => wind_cases(lib, seeds),
        "small-target" => small_target_cases(lib, seeds),
        _ => return None,
    })
}
