//! The model against the published and derived values of xcell-model.md (section 5
//! checklist), and the velocity control system against every trim of the library.

use simulator::autopilot::{Gains, VelocityCommand, VelocityController};
use simulator::disturbance::DisturbanceConfig;
use simulator::model::{Inputs, Model, DT_S};
use simulator::rotor::flap_time_constant_s;
use simulator::sensors::{Estimate, SensorConfig, Sensors};
use simulator::sim::Sim;
use simulator::trim::{modes, trim, TrimSpec};

fn spec(u: f64, v: f64, r: f64) -> TrimSpec {
    TrimSpec {
        u_m_s: u,
        v_m_s: v,
        r_rad_s: r,
    }
}

#[test]
fn hover_trim_has_the_published_torque_collective_and_roll() {
    let m = Model::default();
    let t = trim(&m, spec(0.0, 0.0, 0.0)).unwrap();
    // HB: Q_mr about 6.3 N m; xcell-model.md 1.6 [D]: 6.36 N m.
    assert!((t.q_mr_nm - 6.3).abs() < 0.2, "Q_mr {}", t.q_mr_nm);
    assert!(
        (t.controls.col_rad - 0.10).abs() < 0.005,
        "collective {}",
        t.controls.col_rad
    );
    assert!(
        (t.roll_rad.to_degrees() - 5.0).abs() < 0.3,
        "roll {}",
        t.roll_rad.to_degrees()
    );
    assert!((t.throttle - 0.59).abs() < 0.02, "throttle {}", t.throttle);
    // Thrust balances the weight plus the fuselage download (about 2 %).
    assert!(
        (t.thrust_n - 8.2 * 9.81).abs() / (8.2 * 9.81) < 0.03,
        "thrust {}",
        t.thrust_n
    );
}

#[test]
fn trims_match_the_table_of_section_1_12() {
    // (u, v, r) -> roll deg, pitch deg, collective, tail cmd, throttle
    let rows = [
        ((0.0, 0.0, 0.0), 5.05, 0.0, 0.101, 0.153, 0.59),
        ((1.0, 0.0, 0.0), 5.03, -0.19, 0.101, 0.153, 0.59),
        ((3.0, 0.0, 0.0), 4.89, -0.61, 0.096, 0.151, 0.57),
        ((0.0, 1.0, 0.0), 5.46, 0.0, 0.101, 0.143, 0.59),
        ((0.0, 0.0, 0.2), 5.06, 0.0, 0.101, 0.154, 0.59),
        ((0.0, 0.0, 1.2), 5.09, 0.0, 0.101, 0.163, 0.59),
        ((3.0, 0.0, 0.2), 8.39, -0.61, 0.096, 0.153, 0.57),
        ((3.0, 0.0, 1.2), 24.9, -0.63, 0.101, 0.171, 0.60),
        ((10.0, 0.0, 0.0), 4.29, -4.03, 0.080, 0.093, 0.51),
    ];
    let m = Model::default();
    for ((u, v, r), roll, pitch, col, tail, thr) in rows {
        let t = trim(&m, spec(u, v, r)).unwrap_or_else(|e| panic!("{e}"));
        let ctx = format!("trim u={u} v={v} r={r}: {t:?}");
        assert!((t.roll_rad.to_degrees() - roll).abs() < 0.15, "roll, {ctx}");
        assert!(
            (t.pitch_rad.to_degrees() - pitch).abs() < 0.05,
            "pitch, {ctx}"
        );
        assert!(
            (t.controls.col_rad - col).abs() < 0.002,
            "collective, {ctx}"
        );
        assert!((t.controls.tail_rad - tail).abs() < 0.002, "tail, {ctx}");
        assert!((t.throttle - thr).abs() < 0.01, "throttle, {ctx}");
        // Cyclics stay near zero (a few mrad) and inside the limits.
        assert!(
            t.controls.lat_rad.abs() < 0.02 && t.controls.lon_rad.abs() < 0.02,
            "cyclic, {ctx}"
        );
    }
}

#[test]
fn hover_rotor_body_modes_are_where_the_notes_put_them() {
    let m = Model::default();
    let t = trim(&m, spec(0.0, 0.0, 0.0)).unwrap();
    let ms = modes(&m, &t);
    let near = |re: f64, im: f64| {
        ms.iter()
            .any(|md| (md.re - re).abs() < 0.3 && (md.im - im).abs() < 0.4)
    };
    assert!(near(-4.2, 19.7), "roll rotor-body mode missing: {ms:?}");
    assert!(near(-4.2, 14.1), "pitch rotor-body mode missing: {ms:?}");
    // With the physical dihedral sign every hover mode is stable (the literal sign gives
    // an unstable real lateral root near +0.12 1/s).
    assert!(
        ms.iter().all(|md| md.re < 0.0),
        "unstable hover mode: {ms:?}"
    );
    // Flap time constant and the p/delta_lat DC gain B/tau_e.
    let tau = flap_time_constant_s(&m.params, 167.0);
    assert!((tau - 0.12).abs() < 0.002, "tau_e {tau}");
    assert!((m.params.b_dlat_nom / tau - 35.0).abs() < 1.0);
}

/// Fly the velocity control system from `start` (a trim state, perturbed) with the default
/// sensor noise and lag in the loops; returns the time after which the true heading-frame
/// velocity stays within 0.1 m/s and the true turn rate within 0.02 rad/s of the command.
fn settle_time_s(cmd: VelocityCommand, start: TrimSpec, offset_m_s: f64, seed: u64) -> f64 {
    let m = Model::default();
    let t = trim(&m, start).unwrap();
    let mut s = t.state;
    s.set_pos([0.0, 0.0, -cmd.h_m]);
    let vb = s.vel_body();
    s.set_vel_body(vb + nalgebra::Vector3::new(offset_m_s, offset_m_s, 0.0));
    let mut sim = Sim::new(m, s, &DisturbanceConfig::default(), seed);
    let mut sensors = Sensors::new(SensorConfig::default(), seed);
    let mut ap = VelocityController::new(Gains::default());
    let mut settled_at = 0.0;
    let steps = (20.0 / DT_S) as usize;
    for k in 0..steps {
        let est = sensors.measure(&sim.state, &sim.aux, DT_S);
        let c = ap.update(&est, &cmd, DT_S);
        sim.step(&Inputs::hover(c));
        let (u, v) = Estimate::of(&sim.state).vel_heading();
        let ok = (u - cmd.u_m_s).abs() <= 0.1
            && (v - cmd.v_m_s).abs() <= 0.1
            && (sim.state.heading_rate() - cmd.r_rad_s).abs() <= 0.02;
        if !ok {
            settled_at = (k + 1) as f64 * DT_S;
        }
    }
    assert!(!sim.on_ground, "fell to the ground");
    settled_at
}

fn library_trims() -> Vec<automaton::library::Trim> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cost-tables/library/xcell.toml"
    );
    automaton::library::Library::load(std::path::Path::new(path))
        .unwrap()
        .trims
}

#[test]
fn every_library_trim_settles_within_10_s_from_an_offset_start() {
    for (i, tr) in library_trims().iter().enumerate() {
        let cmd = VelocityCommand {
            u_m_s: tr.u_cmd,
            v_m_s: tr.v_cmd,
            h_m: 20.0,
            r_rad_s: tr.r_cmd,
        };
        let t = settle_time_s(cmd, spec(tr.u_cmd, tr.v_cmd, tr.r_cmd), 0.5, 100 + i as u64);
        eprintln!("trim {} ({}) settles after {t:.2} s", tr.id, tr.description);
        assert!(
            t <= 10.0,
            "trim {} ({}) settles after {t:.2} s",
            tr.id,
            tr.description
        );
    }
}

#[test]
fn every_library_trim_settles_within_10_s_from_hover() {
    for (i, tr) in library_trims().iter().enumerate() {
        let cmd = VelocityCommand {
            u_m_s: tr.u_cmd,
            v_m_s: tr.v_cmd,
            h_m: 20.0,
            r_rad_s: tr.r_cmd,
        };
        let t = settle_time_s(cmd, spec(0.0, 0.0, 0.0), 0.0, 200 + i as u64);
        eprintln!("trim {} ({}) settles after {t:.2} s", tr.id, tr.description);
        assert!(
            t <= 10.0,
            "trim {} ({}) settles after {t:.2} s",
            tr.id,
            tr.description
        );
    }
}

#[test]
fn same_seed_same_flight() {
    let cmd = VelocityCommand {
        u_m_s: 3.0,
        v_m_s: 0.0,
        h_m: 20.0,
        r_rad_s: 0.2,
    };
    let a = settle_time_s(cmd, spec(0.0, 0.0, 0.0), 0.0, 7);
    let b = settle_time_s(cmd, spec(0.0, 0.0, 0.0), 0.0, 7);
    assert_eq!(a, b);
}

/// Characterizes `base` with each loop's feedback gains times each of `factors`, then with
/// 40 ms more estimator lag; panics naming the first that does not settle.
fn assert_settles_under_margins(base: &simulator::characterize::CampaignConfig, factors: &[f64]) {
    use simulator::autopilot::Loop;
    use simulator::characterize::{characterize, CampaignConfig};
    for which in [Loop::Attitude, Loop::Velocity, Loop::Yaw, Loop::Climb] {
        for &f in factors {
            let cfg = CampaignConfig {
                gains: Gains::default().scaled(which, f),
                ..base.clone()
            };
            if let Err(e) = characterize(&cfg, &|_, _| {}) {
                panic!("{which:?} gains x{f}: {e}");
            }
        }
    }
    let mut lagged = base.clone();
    lagged.sensors.lag_steps += 4;
    if let Err(e) = characterize(&lagged, &|_, _| {}) {
        panic!("40 ms more lag: {e}");
    }
}

/// Issue 10's margins: with each loop's feedback gains doubled (6 dB), and separately with
/// 40 ms more estimator lag, every trim and maneuver of the catalogue still settles (a
/// short characterization campaign fails with `NoSettle` otherwise).
#[test]
fn loops_keep_settling_with_doubled_gains_and_extra_lag() {
    let base = simulator::characterize::CampaignConfig {
        runs: 4,
        ..Default::default()
    };
    assert_settles_under_margins(&base, &[2.0]);
}

/// The full envelope (the default flight library, with its corner maneuvers) under the
/// margins its screening used: each loop's gains doubled and halved, and 40 ms more lag.
/// A corner maneuver that does not settle in every run fails this
/// (`automaton::catalog::ENVELOPE_CORNERS_SCREENED_OUT` lists those left out). 16 runs, as
/// the screening flew: the end trims' bands come from the campaign's own deviations, and
/// 4 runs make them too narrow for the fast turns' entries under doubled gains.
#[test]
fn the_envelope_keeps_settling_with_each_loops_gains_doubled_and_halved() {
    let base = simulator::characterize::CampaignConfig {
        runs: 16,
        catalog: automaton::catalog::Catalog::envelope(),
        ..Default::default()
    };
    assert_settles_under_margins(&base, &[2.0, 0.5]);
}

/// Issue 10's responses, from the committed (100-run) library: hover to 3 m/s no slower
/// than the paper's 3.2 s, and a stop from 3 m/s under 2.5 s. Since the engine-torque
/// feed-forward (stop 22) the loop is faster than the paper's, by more than its 30 %: the
/// displacement is held between half and all of T_p at 3 m/s (a vehicle that reaches 3 m/s
/// at a steady 4 m/s^2 or less, and never exceeds it).
#[test]
fn committed_library_accelerates_no_slower_than_the_paper_and_stops_from_3_m_s_under_2_5_s() {
    let lib = automaton::Library::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cost-tables/library/xcell.toml"
    ))
    .unwrap();
    let m = |from: u32, to: u32| {
        lib.maneuvers
            .iter()
            .find(|m| m.from == from && m.to == to)
            .unwrap()
    };
    let go = m(1, 4);
    assert!(go.duration <= 3.2, "{go:?}");
    assert!(
        go.dx >= 0.5 * 3.0 * go.duration && go.dx <= 3.0 * go.duration,
        "{go:?}"
    );
    let stop = m(4, 1);
    assert!(stop.duration < 2.5, "{stop:?}");
}
