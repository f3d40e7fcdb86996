//! Criterion benchmarks of the physics step (one RK4 step of the model) and of one closed-
//! loop step (sensors, velocity control system, step with wind, turbulence and ground).
//! `xcell-sim bench` prints the same as real-time factors.
use criterion::{criterion_group, criterion_main, Criterion};
use simulator::autopilot::{Gains, VelocityCommand, VelocityController};
use simulator::disturbance::DisturbanceConfig;
use simulator::model::{Inputs, Model, DT_S};
use simulator::sensors::{SensorConfig, Sensors};
use simulator::sim::Sim;
use simulator::trim::{trim, TrimSpec};

fn benches(c: &mut Criterion) {
    let m = Model::default();
    let t = trim(
        &m,
        TrimSpec {
            u_m_s: 3.0,
            v_m_s: 0.0,
            r_rad_s: 0.2,
        },
    )
    .unwrap();
    let mut s = t.state;
    s.set_pos([0.0, 0.0, -50.0]);
    let inp = Inputs::hover(t.controls);
    let wind = nalgebra::Vector3::zeros();
    c.bench_function("model rk4 step (dt 0.01 s)", |b| {
        let mut x = s;
        b.iter(|| {
            x = m.rk4_step(&x, &inp, wind, 0.035, DT_S).0;
        })
    });
    let dist = DisturbanceConfig {
        gust_sigma_m_s: 0.5,
        ..Default::default()
    };
    let mut sim = Sim::new(m.clone(), s, &dist, 1);
    let mut sensors = Sensors::new(SensorConfig::default(), 1);
    let mut ap = VelocityController::new(Gains::default());
    let cmd = VelocityCommand {
        u_m_s: 3.0,
        v_m_s: 0.0,
        h_m: 50.0,
        r_rad_s: 0.2,
    };
    c.bench_function("closed-loop step (sensors + VCS + sim)", |b| {
        b.iter(|| {
            let est = sensors.measure(&sim.state, &sim.aux, DT_S);
            let u = ap.update(&est, &cmd, DT_S);
            sim.step(&Inputs::hover(u));
        })
    });
}

criterion_group!(physics, benches);
criterion_main!(physics);
