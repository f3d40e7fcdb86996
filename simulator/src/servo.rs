//! Actuator dynamics (HB section 15.5, xcell-model.md 1.11).
//!
//! Swashplate servos (Futaba S9402, identified under load):
//! `H(s) = (s/T_z + 1)/(s/T_p + 1) * w_n^2/(s^2 + 2 zeta w_n s + w_n^2)` with the corner
//! frequencies T_z = 104 rad/s and T_p = 33 rad/s (HB prints the unit "s"; their placement
//! makes them corner frequencies, which reproduces HB's "90 deg lag at about 30 rad/s"),
//! w_n = 36 rad/s, zeta = 0.5. Tail servo (Futaba S9450): second order, 44 rad/s, zeta 0.6.

/// Lead-lag zero and pole, rad/s.
pub const SWASH_TZ_RAD_S: f64 = 104.0;
pub const SWASH_TP_RAD_S: f64 = 33.0;
pub const SWASH_WN_RAD_S: f64 = 36.0;
pub const SWASH_ZETA: f64 = 0.5;
pub const TAIL_WN_RAD_S: f64 = 44.0;
pub const TAIL_ZETA: f64 = 0.6;

/// Swashplate servo: state [lag, position, velocity]; returns the state derivative.
/// The output (blade pitch) is `x[1]`.
pub fn swash_derivative(x: [f64; 3], command: f64) -> [f64; 3] {
    let ratio = SWASH_TP_RAD_S / SWASH_TZ_RAD_S;
    let lag_dot = SWASH_TP_RAD_S * (command - x[0]);
    let lead_lag_out = ratio * command + (1.0 - ratio) * x[0];
    let w = SWASH_WN_RAD_S;
    [
        lag_dot,
        x[2],
        w * w * (lead_lag_out - x[1]) - 2.0 * SWASH_ZETA * w * x[2],
    ]
}

/// Tail servo: state [position, velocity]; the output is `x[0]`.
pub fn tail_derivative(x: [f64; 2], command: f64) -> [f64; 2] {
    let w = TAIL_WN_RAD_S;
    [x[1], w * w * (command - x[0]) - 2.0 * TAIL_ZETA * w * x[1]]
}
