//! Tuning aid for the velocity control system: runs a short characterization campaign with
//! the gains given as JSON (fields of `autopilot::Gains`, missing ones default) and prints
//! the paper's sample maneuvers and trims beside ours.
//!
//! `cargo run --release -p simulator --example tune -- '{"k_u":0.1}' [RUNS]`
use simulator::autopilot::Gains;
use simulator::characterize::{characterize, comparison_markdown, CampaignConfig};

fn envelope_from_env() -> bool {
    std::env::var("CATALOG").is_ok_and(|c| c.starts_with("envelope"))
}

/// CATALOG=envelope or envelope-corners (the screening's rejects), else the paper's.
fn catalog() -> automaton::catalog::Catalog {
    std::env::var("CATALOG")
        .ok()
        .and_then(|name| automaton::catalog::Catalog::by_name(&name))
        .unwrap_or_else(automaton::catalog::Catalog::paper)
}

/// ONE_BY_ONE=1 [FROM_ID=N]: each maneuver (id N on) in a campaign of its own, so that
/// every failing one is listed, not only the first: its two trims, hover and the straight
/// trims of their speeds (the way back to hover a library needs), with the catalogue's
/// maneuvers among those.
fn one_by_one(cfg: &CampaignConfig) {
    let from_id: u32 = std::env::var("FROM_ID").map_or(1, |v| v.parse().expect("FROM_ID"));
    let all = &cfg.catalog;
    for m in all.maneuvers.iter().filter(|m| m.id >= from_id) {
        let speed = |id: u32| all.trim(id).map_or(0.0, |t| t.u_cmd);
        let (ua, ub) = (speed(m.from), speed(m.to));
        let keep = |t: &automaton::catalog::CatalogTrim| {
            let straight = t.v_cmd == 0.0 && t.r_cmd == 0.0;
            t.id == m.from
                || t.id == m.to
                || (straight && (t.u_cmd == 0.0 || t.u_cmd == ua || t.u_cmd == ub))
        };
        let mut one = cfg.clone();
        one.catalog.trims.retain(keep);
        let kept: Vec<u32> = one.catalog.trims.iter().map(|t| t.id).collect();
        one.catalog.maneuvers.retain(|x| {
            x.id == m.id || (x.id < from_id && kept.contains(&x.from) && kept.contains(&x.to))
        });
        match characterize(&one, &|_, _| {}) {
            Ok(_) => println!("ok: maneuver {} ({})", m.id, m.description),
            Err(e) => println!("FAILED: {e}"),
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let gains_json = args.next().unwrap_or_else(|| "{}".into());
    let runs: usize = args.next().map_or(8, |r| r.parse().expect("RUNS"));
    // The same parser as `xcell-sim --gains` (unknown names refused).
    let mut gains = simulator::app::gains_from_json(&gains_json).expect("gains JSON");
    // SCALE=attitude:2 (or velocity, yaw, climb): that loop's feedback gains times 2.
    if let Ok(sc) = std::env::var("SCALE") {
        use simulator::autopilot::Loop;
        let (name, f) = sc.split_once(':').expect("SCALE=LOOP:FACTOR");
        let which = match name {
            "attitude" => Loop::Attitude,
            "velocity" => Loop::Velocity,
            "yaw" => Loop::Yaw,
            _ => Loop::Climb,
        };
        gains = gains.scaled(which, f.parse().expect("factor"));
    }
    let mut sensors = simulator::sensors::SensorConfig::default();
    if let Ok(l) = std::env::var("LAG_STEPS") {
        sensors.lag_steps = l.parse().expect("LAG_STEPS");
    }
    // CATALOG=envelope: the full-envelope catalogue, every maneuver printed.
    let envelope = envelope_from_env();
    let cfg = CampaignConfig {
        runs,
        gains,
        sensors,
        catalog: catalog(),
        ..CampaignConfig::default()
    };
    if let Some(pair) = args.next() {
        trace(gains, &pair);
        return;
    }
    if std::env::var("ONE_BY_ONE").is_ok() {
        one_by_one(&cfg);
        return;
    }
    let t0 = std::time::Instant::now();
    match characterize(&cfg, &|_, _| {}) {
        Ok(lib) if envelope => {
            for m in &lib.maneuvers {
                println!(
                    "maneuver {} {}->{}: T {:.2} (+{:.2}) s, dx {:.2} dy {:.2} m, dpsi {:.1} deg",
                    m.id, m.from, m.to, m.duration, m.eps_duration, m.dx, m.dy, m.dpsi_deg
                );
            }
            println!("{:.1} s", t0.elapsed().as_secs_f64());
        }
        Ok(lib) => {
            let paper = automaton::Library::parse(
                include_str!("../../automaton/tests/fixtures/paper-samples.toml"),
                std::path::Path::new("paper-samples.toml"),
            )
            .expect("paper samples");
            let md = comparison_markdown(&lib, &paper, &cfg);
            for line in md.lines().filter(|l| l.starts_with("| ")) {
                println!("{line}");
            }
            for m in &lib.maneuvers {
                if [(1, 4), (4, 1), (4, 20), (20, 4), (1, 3), (3, 1)].contains(&(m.from, m.to)) {
                    println!(
                        "maneuver {} {}->{}: T {:.2} (+{:.2}) s, dx {:.2} dy {:.2} m, dpsi {:.1} deg",
                        m.id, m.from, m.to, m.duration, m.eps_duration, m.dx, m.dy, m.dpsi_deg
                    );
                }
            }
            println!("gains {gains:?}\n{:.1} s", t0.elapsed().as_secs_f64());
        }
        Err(e) => println!("FAILED: {e}"),
    }
}

/// One run of FROM,TO trims (catalogue ids), nominal model, perfect sensors, no wind.
fn trace(gains: Gains, pair: &str) {
    use simulator::autopilot::{VelocityCommand, VelocityController};
    use simulator::disturbance::DisturbanceConfig;
    use simulator::model::{Model, DT_S};
    use simulator::sensors::{Estimate, SensorConfig, Sensors};
    use simulator::sim::{ClosedLoop, Sim};
    use simulator::trim::{trim, TrimSpec};
    // FROM,TO: catalogue trim ids of the paper (or of CATALOG=envelope).
    let catalog = catalog();
    let ids: Vec<u32> = pair.split(',').map(|x| x.parse().expect("id")).collect();
    let spec = |id: u32| {
        let t = catalog.trims.iter().find(|t| t.id == id).expect("trim id");
        (t.u_cmd, t.v_cmd, t.r_cmd)
    };
    let (a, b) = (spec(ids[0]), spec(ids[1]));
    let m = Model::default();
    let t = trim(
        &m,
        TrimSpec {
            u_m_s: a.0,
            v_m_s: a.1,
            r_rad_s: a.2,
        },
    )
    .expect("trim");
    let mut s = t.state;
    s.set_pos([0.0, 0.0, -30.0]);
    let mut sim = Sim::new(m, s, &DisturbanceConfig::default(), 1);
    sim.on_ground = false;
    let sensors = if std::env::var("PERFECT").is_ok() {
        SensorConfig::perfect()
    } else {
        SensorConfig::default()
    };
    let mut lp = ClosedLoop::new(
        sim,
        Sensors::new(sensors, 1),
        VelocityController::new(gains),
    );
    let cmd = |x: (f64, f64, f64)| VelocityCommand {
        u_m_s: x.0,
        v_m_s: x.1,
        h_m: 30.0,
        r_rad_s: x.2,
    };
    for _ in 0..500 {
        lp.step(&cmd(a));
    }
    let p0 = lp.sim.state.pos();
    // STEPS=N: trace N steps of 10 ms (default 400).
    let steps: usize = std::env::var("STEPS").map_or(400, |s| s.parse().expect("STEPS"));
    for k in 0..steps {
        let c = lp.ap.update(&lp.est, &cmd(b), DT_S);
        lp.sim.step(&simulator::model::Inputs::hover(c));
        lp.est = lp.sensors.measure(&lp.sim.state, &lp.sim.aux, DT_S);
        if k % 5 == 4 {
            let tr = Estimate::of(&lp.sim.state);
            let (u, v) = tr.vel_heading();
            let p = lp.sim.state.pos() - p0;
            println!(
                "{:.2} u {:+.3} v {:+.3} r {:+.3} roll {:+.1} pitch {:+.1} h {:+.2} pos {:+.2},{:+.2} col {:+.4} tail {:+.4} qe {:+.2} qmr {:+.2} thr {:.3} om {:.1}",
                (k + 1) as f64 * DT_S, u, v, lp.sim.state.heading_rate(),
                tr.roll_rad.to_degrees(), tr.pitch_rad.to_degrees(), tr.altitude_m() - 30.0, p[0], p[1], c.col_rad, c.tail_rad, lp.sim.aux.q_engine_nm, lp.sim.aux.q_mr_nm,
                lp.sim.aux.throttle, lp.sim.state.omega()
            );
        }
    }
}
