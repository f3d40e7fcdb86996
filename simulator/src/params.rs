//! Every physical parameter of the X-Cell 60 model, in one place, each with its source.
//!
//! "HB" is V. Gavrilets, *Dynamic Model for a Miniature Aerobatic Helicopter*, Handbook of
//! Unmanned Aerial Vehicles, Springer 2015, ch. 15 (DOI 10.1007/978-90-481-9707-1_54); "HB
//! Table 15.1" is its parameter table for the MIT instrumented X-Cell 60 SE. The project's
//! restatement is `shared/design/xcell-model.md` section 1.3; values not in the table are
//! marked with where they come from.

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s^2 (xcell-model.md 1.3, "[D]").
pub const G_M_S2: f64 = 9.81;

/// Physical parameters of the helicopter. Units are in the field names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Mass with avionics (HB Table 15.1).
    pub mass_kg: f64,
    /// Principal inertias about body x, y, z (HB Table 15.1, torsional pendulum).
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
    pub izz_kg_m2: f64,
    /// Air density. HB gives none; 1.204 is sea level at 20 C (xcell-model.md 1.3 [D]).
    pub rho_kg_m3: f64,

    // --- main rotor (HB Table 15.1) ---
    /// Effective hub torsional stiffness (flight-identified).
    pub k_beta_nm_rad: f64,
    /// Stabilizer-bar Lock number; sets the flap time constant tau_e = 16/(gamma_fb Omega).
    pub gamma_fb: f64,
    /// Lateral and longitudinal cyclic to flap gains at nominal rotor speed, rad/rad.
    pub b_dlat_nom: f64,
    pub a_dlon_nom: f64,
    /// Scaling of the flap response to speed.
    pub k_mu: f64,
    /// Nominal main-rotor speed (governor command).
    pub omega_nom_rad_s: f64,
    pub r_mr_m: f64,
    pub c_mr_m: f64,
    /// Main blade lift-curve slope, 1/rad.
    pub a_mr: f64,
    pub cd0_mr: f64,
    pub ct_max_mr: f64,
    /// Hub height above the c.g.
    pub h_mr_m: f64,
    /// Wake contraction coefficient in the inflow equation (HB text, eta_w = 0.9).
    pub eta_w: f64,
    /// Rotor inertia seen by the governor: 2.5 I_beta = 2.5 * 0.038 (HB text).
    pub i_rot_kg_m2: f64,

    // --- tail rotor (HB Table 15.1) ---
    pub r_tr_m: f64,
    pub c_tr_m: f64,
    pub a_tr: f64,
    pub cd0_tr: f64,
    pub ct_max_tr: f64,
    /// Tail / main gear ratio.
    pub n_tr: f64,
    /// Tail pitch offset: delta_r = delta_r_cmd + delta_r_trim.
    pub delta_r_trim_rad: f64,
    /// Tail-rotor hub behind and above the c.g.
    pub l_tr_m: f64,
    pub h_tr_m: f64,

    // --- fins and fuselage (HB Table 15.1) ---
    pub s_vf_m2: f64,
    pub cl_alpha_vf: f64,
    /// Fraction of the vertical fin in the tail-rotor wash.
    pub eps_vf_tr: f64,
    pub s_ht_m2: f64,
    pub cl_alpha_ht: f64,
    pub l_ht_m: f64,
    pub s_x_fus_m2: f64,
    pub s_y_fus_m2: f64,
    pub s_z_fus_m2: f64,

    // --- engine and governor (HB Table 15.1 and 15.28-15.34) ---
    pub p_eng_max_w: f64,
    /// Governor PI gains: delta_t = K_p (Omega_c - Omega) + K_i omega_i.
    pub gov_kp_s_rad: f64,
    pub gov_ki_1_rad: f64,

    // --- actuators (HB section 15.5) ---
    /// Command limits: |lat|, |lon|, |col|, |tail cmd|.
    pub lim_lat_rad: f64,
    pub lim_lon_rad: f64,
    pub lim_col_rad: f64,
    pub lim_tail_rad: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self::XCELL_60
    }
}

impl Params {
    /// HB Table 15.1 (MIT instrumented X-Cell 60 SE).
    pub const XCELL_60: Params = Params {
        mass_kg: 8.2,
        ixx_kg_m2: 0.18,
        iyy_kg_m2: 0.34,
        izz_kg_m2: 0.28,
        rho_kg_m3: 1.204,
        k_beta_nm_rad: 54.0,
        gamma_fb: 0.8,
        b_dlat_nom: 4.2,
        a_dlon_nom: 4.2,
        k_mu: 0.2,
        omega_nom_rad_s: 167.0,
        r_mr_m: 0.775,
        c_mr_m: 0.058,
        a_mr: 5.5,
        cd0_mr: 0.024,
        ct_max_mr: 0.0055,
        h_mr_m: 0.235,
        eta_w: 0.9,
        i_rot_kg_m2: 2.5 * 0.038,
        r_tr_m: 0.13,
        c_tr_m: 0.029,
        a_tr: 5.0,
        cd0_tr: 0.024,
        ct_max_tr: 0.05,
        n_tr: 4.66,
        delta_r_trim_rad: 0.1,
        l_tr_m: 0.91,
        h_tr_m: 0.08,
        s_vf_m2: 0.012,
        cl_alpha_vf: 2.0,
        eps_vf_tr: 0.2,
        s_ht_m2: 0.01,
        cl_alpha_ht: 3.0,
        l_ht_m: 0.71,
        s_x_fus_m2: 0.1,
        s_y_fus_m2: 0.22,
        s_z_fus_m2: 0.15,
        p_eng_max_w: 2000.0,
        gov_kp_s_rad: 0.01,
        gov_ki_1_rad: 0.02,
        lim_lat_rad: 0.096,
        lim_lon_rad: 0.096,
        lim_col_rad: 0.183,
        lim_tail_rad: 0.38,
    };

    /// Main-rotor solidity sigma = 2c/(pi R) (two blades).
    pub fn sigma_mr(&self) -> f64 {
        2.0 * self.c_mr_m / (std::f64::consts::PI * self.r_mr_m)
    }

    /// Tail-rotor solidity.
    pub fn sigma_tr(&self) -> f64 {
        2.0 * self.c_tr_m / (std::f64::consts::PI * self.r_tr_m)
    }

    /// Fin blockage factor f_t = 1 - 3/4 S_vf/(pi R_tr^2) (HB 15.51).
    pub fn fin_blockage(&self) -> f64 {
        1.0 - 0.75 * self.s_vf_m2 / (std::f64::consts::PI * self.r_tr_m * self.r_tr_m)
    }
}

/// The four swashplate/tail commands, in blade-pitch radians.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Controls {
    /// Lateral cyclic (+ rolls right).
    pub lat_rad: f64,
    /// Longitudinal cyclic (+ pitches nose up).
    pub lon_rad: f64,
    /// Main-rotor collective theta_0 (+ climbs).
    pub col_rad: f64,
    /// Tail-rotor pitch command, before the delta_r_trim offset (+ yaws right).
    pub tail_rad: f64,
}

impl Controls {
    /// Clamp every channel to the HB section 15.5 limits.
    pub fn clamped(self, p: &Params) -> Self {
        Self {
            lat_rad: self.lat_rad.clamp(-p.lim_lat_rad, p.lim_lat_rad),
            lon_rad: self.lon_rad.clamp(-p.lim_lon_rad, p.lim_lon_rad),
            col_rad: self.col_rad.clamp(-p.lim_col_rad, p.lim_col_rad),
            tail_rad: self.tail_rad.clamp(-p.lim_tail_rad, p.lim_tail_rad),
        }
    }
}
