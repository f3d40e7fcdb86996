//! The flight battery: what BATTERY_STATUS and SYS_STATUS report, following the rotor power.
//!
//! A 6S LiPo of 5,000 mAh (the size an X-Cell 60 class electric conversion flies; the model's
//! engine power, HB's throttle 0-1, maps to the current: 60 A at full throttle, about 35 A in
//! hover at the trimmed throttle 0.59), plus 0.5 A of avionics. The open-circuit cell voltage
//! falls linearly from 4.2 V full to 3.5 V empty (a LiPo's usable plateau, simplified), and an
//! internal resistance of 5 mOhm per cell sags it under load. Synchronous and allocation-free.

/// Cells in series.
pub const CELLS: usize = 6;
pub const CAPACITY_MAH: f64 = 5000.0;
/// Current at full throttle, A.
pub const FULL_THROTTLE_A: f64 = 60.0;
pub const AVIONICS_A: f64 = 0.5;
pub const CELL_FULL_V: f64 = 4.2;
pub const CELL_EMPTY_V: f64 = 3.5;
pub const CELL_RESISTANCE_OHM: f64 = 0.005;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Battery {
    pub consumed_mah: f64,
    pub energy_j: f64,
    pub current_a: f64,
}

impl Battery {
    /// Advance by `dt_s` at `throttle` (0 when the rotor does not run).
    pub fn step(&mut self, throttle: f64, dt_s: f64) {
        self.current_a = AVIONICS_A + FULL_THROTTLE_A * throttle.clamp(0.0, 1.0);
        self.consumed_mah += self.current_a * dt_s / 3.6;
        self.energy_j += self.voltage_v() * self.current_a * dt_s;
    }

    /// Remaining charge, 0..1.
    pub fn remaining(&self) -> f64 {
        (1.0 - self.consumed_mah / CAPACITY_MAH).clamp(0.0, 1.0)
    }

    /// Loaded voltage of one cell, V.
    pub fn cell_v(&self) -> f64 {
        CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self.remaining()
            - self.current_a * CELL_RESISTANCE_OHM
    }

    /// Pack voltage, V.
    pub fn voltage_v(&self) -> f64 {
        self.cell_v() * CELLS as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_drains_the_pack_and_sags_the_voltage() {
        let mut b = Battery::default();
        b.step(0.0, 0.01);
        let idle_v = b.voltage_v();
        assert!((idle_v - 25.2).abs() < 0.05, "{idle_v}");
        for _ in 0..(60 * 100) {
            b.step(0.59, 0.01); // one minute of hover
        }
        assert!((b.current_a - 35.9).abs() < 0.1);
        assert!((b.consumed_mah - 598.3).abs() < 1.0, "{}", b.consumed_mah);
        assert!(b.remaining() < 0.89 && b.voltage_v() < idle_v - 1.0);
    }
}
