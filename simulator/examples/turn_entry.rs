//! Prints the response of the velocity control system to a step from forward flight at
//! 3 m/s into a turn (default the 1.2 rad/s left turn), perfect sensors: the transient behind
//! the turn-entry maneuvers' durations in the characterized library.
use simulator::{autopilot::*, disturbance::*, model::*, sensors::*, sim::*, trim::*};
fn main() {
    let m = Model::default();
    let lag: f64 = std::env::args()
        .nth(1)
        .map(|a| a.parse().unwrap())
        .unwrap_or(0.5);
    let _ = lag;
    let t = trim(
        &m,
        TrimSpec {
            u_m_s: 3.0,
            v_m_s: 0.0,
            r_rad_s: 0.0,
        },
    )
    .unwrap();
    let mut s = t.state;
    s.set_pos([0.0, 0.0, -30.0]);
    let mut sim = Sim::new(m, s, &DisturbanceConfig::default(), 1);
    let mut sens = Sensors::new(SensorConfig::perfect(), 1);
    let mut ap = VelocityController::new(Gains::default());
    let r: f64 = std::env::args()
        .nth(2)
        .map(|a| a.parse().unwrap())
        .unwrap_or(-1.2);
    let pre = VelocityCommand {
        u_m_s: 3.0,
        v_m_s: 0.0,
        h_m: 30.0,
        r_rad_s: 0.0,
    };
    for _ in 0..200 {
        let est = sens.measure(&sim.state, &sim.aux, DT_S);
        let c = ap.update(&est, &pre, DT_S);
        sim.step(&Inputs::hover(c));
    }
    let cmd = VelocityCommand {
        u_m_s: 3.0,
        v_m_s: 0.0,
        h_m: 30.0,
        r_rad_s: r,
    };
    for k in 0..600 {
        let est = sens.measure(&sim.state, &sim.aux, DT_S);
        let c = ap.update(&est, &cmd, DT_S);
        sim.step(&Inputs::hover(c));
        if k % 20 == 19 {
            let tr = Estimate::of(&sim.state);
            let (u, v) = tr.vel_heading();
            println!(
                "{:.1} u {:+.3} v {:+.3} r {:+.3} roll {:+.1}",
                (k + 1) as f64 * DT_S,
                u,
                v,
                sim.state.heading_rate(),
                tr.roll_rad.to_degrees()
            );
        }
    }
}
