//! Figures for `xcell-sim bench`: physics real-time factor on one core.

use crate::autopilot::{Gains, VelocityCommand, VelocityController};
use crate::disturbance::DisturbanceConfig;
use crate::model::{Inputs, Model, DT_S};
use crate::sensors::{SensorConfig, Sensors};
use crate::sim::{ClosedLoop, Sim};
use crate::trim::{trim, TrimSpec};
use std::time::Instant;

/// Time `seconds` of simulated flight, three ways: the bare RK4 model step (the baseline),
/// the step with ground contact and turbulence, and the full closed loop (sensors and the
/// velocity control system at 100 Hz). Prints steps per second and real-time factors.
pub fn physics(seconds: f64) -> anyhow::Result<()> {
    let m = Model::default();
    let t = trim(
        &m,
        TrimSpec {
            u_m_s: 3.0,
            v_m_s: 0.0,
            r_rad_s: 0.2,
        },
    )?;
    let steps = (seconds / DT_S) as usize;
    let inp = Inputs::hover(t.controls);

    // Warm the trim table outside the timings.
    let _ = crate::autopilot::TrimTable::nominal();

    let mut s = t.state;
    s.set_pos([0.0, 0.0, -50.0]);
    let wind = nalgebra::Vector3::zeros();
    let t0 = Instant::now();
    let mut guess = 0.035;
    let mut x = s;
    for _ in 0..steps {
        let (n, aux) = m.rk4_step(&x, &inp, wind, guess, DT_S);
        guess = aux.lambda0;
        x = n;
    }
    let bare = t0.elapsed().as_secs_f64();
    std::hint::black_box(x);

    let dist = DisturbanceConfig {
        gust_sigma_m_s: 0.5,
        ..Default::default()
    };
    let mut sim = Sim::new(m.clone(), s, &dist, 1);
    let t0 = Instant::now();
    for _ in 0..steps {
        sim.step(&inp);
    }
    let with_env = t0.elapsed().as_secs_f64();

    let mut lp = ClosedLoop::new(
        Sim::new(m, s, &dist, 1),
        Sensors::new(SensorConfig::default(), 1),
        VelocityController::new(Gains::default()),
    );
    let cmd = VelocityCommand {
        u_m_s: 3.0,
        v_m_s: 0.0,
        h_m: 50.0,
        r_rad_s: 0.2,
    };
    let t0 = Instant::now();
    for _ in 0..steps {
        lp.step(&cmd);
    }
    let closed = t0.elapsed().as_secs_f64();

    println!("physics benchmark: {seconds} s simulated at dt = {DT_S} s ({steps} steps), one core");
    for (name, wall) in [
        ("bare RK4 model step", bare),
        ("+ ground, turbulence", with_env),
        ("+ sensors, velocity control", closed),
    ] {
        println!(
            "  {name:<30} {:8.2} us/step  {:10.0} steps/s  real-time factor {:8.0}x  ({:.2}x the bare step)",
            wall / steps as f64 * 1e6,
            steps as f64 / wall,
            seconds / wall,
            wall / bare
        );
    }
    Ok(())
}
