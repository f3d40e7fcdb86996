//! One simulated helicopter: model, state, wind and ground contact, stepped at [`DT_S`].
//!
//! Ground contact is not in the published model (HB). We use the simplest behaviour that
//! is right for a helicopter on skids on flat ground at height `ground_down_m` (NED z):
//! while landed the body is held level at its heading with zero velocity and rates (the
//! rotor, flap, governor and servo states evolve normally); it lifts off when the
//! aerodynamic force would accelerate it upward; it lands when it reaches the ground
//! descending, and the touchdown vertical speed is recorded so a hard landing can be told.

use crate::autopilot::{VelocityCommand, VelocityController};
use crate::disturbance::{DisturbanceConfig, Turbulence};
use crate::model::{Aux, Inputs, Model, State, DT_S};
use crate::params::G_M_S2;
use crate::sensors::{Estimate, Sensors};
use nalgebra::{UnitQuaternion, Vector3};

/// A helicopter in the world.
#[derive(Clone, Debug)]
pub struct Sim {
    pub model: Model,
    pub state: State,
    pub time_s: f64,
    /// Ground height in NED (0: the origin is on the ground).
    pub ground_down_m: f64,
    pub on_ground: bool,
    /// Vertical speed at the last touchdown, m/s (down positive).
    pub last_touchdown_m_s: Option<f64>,
    pub aux: Aux,
    wind_ned_m_s: Vector3<f64>,
    turbulence: Turbulence,
    inflow_guess: f64,
}

impl Sim {
    /// A vehicle at `state`; on the ground if the state is at or below the ground.
    pub fn new(model: Model, state: State, disturbances: &DisturbanceConfig, seed: u64) -> Self {
        let ground_down_m = 0.0;
        let on_ground = state.0[2] >= ground_down_m - 1e-6;
        Self {
            model,
            state,
            time_s: 0.0,
            ground_down_m,
            on_ground,
            last_touchdown_m_s: None,
            aux: Aux::default(),
            wind_ned_m_s: Vector3::from(disturbances.wind_ned_m_s),
            turbulence: Turbulence::new(disturbances.gust_sigma_m_s, seed),
            inflow_guess: 0.035,
        }
    }

    /// Current air velocity (mean wind plus the last gust), NED.
    pub fn wind_ned(&self) -> Vector3<f64> {
        self.wind_ned_m_s
    }

    /// Advance one step of [`DT_S`] with `inputs` held.
    pub fn step(&mut self, inputs: &Inputs) {
        let airspeed = (self.state.vel_ned() - self.wind_ned_m_s).norm();
        let gust = self.turbulence.step(airspeed, DT_S);
        let wind = self.wind_ned_m_s + gust;
        let (next, aux) = self
            .model
            .rk4_step(&self.state, inputs, wind, self.inflow_guess, DT_S);
        self.aux = aux;
        self.inflow_guess = aux.lambda0;
        self.time_s += DT_S;
        if self.on_ground {
            // Would the free body accelerate upward? (NED down component of specific force + g.)
            let f_ned = self.state.quat() * Vector3::from(aux.force_body_n);
            let a_down = f_ned[2] / self.model.params.mass_kg + G_M_S2;
            if a_down < 0.0 {
                self.on_ground = false;
                self.state = next;
            } else {
                self.state = Self::held(&next, &self.state, self.ground_down_m);
            }
        } else {
            self.state = next;
            if self.state.0[2] >= self.ground_down_m {
                let vz = self.state.vel_ned()[2];
                self.last_touchdown_m_s = Some(vz.max(0.0));
                self.on_ground = true;
                self.state = Self::held(&self.state, &self.state, self.ground_down_m);
            }
        }
    }

    /// The state `next` with the body held on the ground where `prev` stood.
    fn held(next: &State, prev: &State, ground: f64) -> State {
        let mut s = *next;
        let p = prev.pos();
        s.set_pos([p[0], p[1], ground]);
        let (_, _, yaw) = prev.euler();
        s.set_quat(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw));
        s.set_vel_body(Vector3::zeros());
        s.set_rates(Vector3::zeros());
        s
    }

    /// Height above the ground, m.
    pub fn height_m(&self) -> f64 {
        self.ground_down_m - self.state.0[2]
    }
}

/// A vehicle flown by the velocity control system on its own (noisy, lagged) sensors: the
/// loop every closed-loop user of the model runs (characterization, evaluation, benchmarks).
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    pub sim: Sim,
    pub sensors: Sensors,
    pub ap: VelocityController,
    /// What the loops see, after the last step.
    pub est: Estimate,
}

impl ClosedLoop {
    /// The X-Cell 60 in flight from `state`: its parameters spread by `param_spread` (
    /// `disturbance::perturb_params`), the disturbances, sensors and velocity-control gains
    /// given, every random process seeded from `seed`. How the in-process experiment
    /// (`eval`) and the characterization assemble the helicopter.
    pub fn xcell_in_flight(
        state: State,
        disturbances: &DisturbanceConfig,
        param_spread: f64,
        sensors: crate::sensors::SensorConfig,
        gains: crate::autopilot::Gains,
        seed: u64,
    ) -> Self {
        let params = crate::disturbance::perturb_params(
            &crate::params::Params::XCELL_60,
            param_spread,
            seed,
        );
        let mut sim = Sim::new(Model::new(params), state, disturbances, seed);
        sim.on_ground = false;
        Self::new(
            sim,
            Sensors::new(sensors, seed),
            VelocityController::new(gains),
        )
    }

    pub fn new(sim: Sim, mut sensors: Sensors, ap: VelocityController) -> Self {
        let est = sensors.measure(&sim.state, &sim.aux, DT_S);
        Self {
            sim,
            sensors,
            ap,
            est,
        }
    }

    /// One control update and physics step of [`DT_S`] toward `cmd`.
    pub fn step(&mut self, cmd: &VelocityCommand) {
        let c = self.ap.update(&self.est, cmd, DT_S);
        self.sim.step(&Inputs::hover(c));
        self.est = self.sensors.measure(&self.sim.state, &self.sim.aux, DT_S);
    }

    /// Forget the sensor lag line and measure afresh (after the state was moved).
    pub fn restart_sensors(&mut self) {
        self.sensors.reset();
        self.est = self.sensors.measure(&self.sim.state, &self.sim.aux, DT_S);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Controls;

    #[test]
    fn rests_on_the_ground_with_rotor_stopped() {
        let s = State::at_rest([0.0, 0.0, 0.0], 0.3);
        let mut sim = Sim::new(Model::default(), s, &DisturbanceConfig::default(), 1);
        let inp = Inputs {
            controls: Controls::default(),
            omega_cmd_rad_s: 0.0,
            engine_on: false,
        };
        for _ in 0..200 {
            sim.step(&inp);
        }
        assert!(sim.on_ground);
        assert!(sim.state.pos().norm() < 1e-9);
        assert!((sim.state.euler().2 - 0.3).abs() < 1e-9);
    }
}
