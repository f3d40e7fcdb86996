//! The PARAM protocol subset that ground stations need to connect, with the ArduCopter
//! parameters the simulated vehicle actually uses (names, units and defaults as ArduPilot).

use mavlink::dialects::ardupilotmega::*;

/// The parameters the vehicle uses, typed: the physics and the modes read them by id
/// (an array index), in SI units through the accessors below; names are for the PARAM
/// protocol only. Order = PARAM index order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum P {
    MavSysid,
    FrameClass,
    ArmingCheck,
    DisarmDelay,
    GuidTimeout,
    RcOverrideTime,
    HRscRunupTime,
    WpnavSpeed,
    MavGcsSysid,
    MavOptions,
    WpnavSpeedUp,
    WpnavSpeedDn,
    WpnavRadius,
    WpnavAccel,
    LandSpeed,
    RtlAlt,
    AngleMax,
    AtcRateYMax,
}

/// One parameter's definition: ArduPilot's name, default (in ArduPilot's units), type and
/// range (a PARAM_SET outside it is clamped, as ArduPilot's own ranges document).
struct Def {
    id: P,
    name: &'static str,
    default: f32,
    kind: MavParamType,
    min: f32,
    max: f32,
}

const fn def(
    id: P,
    name: &'static str,
    default: f32,
    kind: MavParamType,
    min: f32,
    max: f32,
) -> Def {
    Def {
        id,
        name,
        default,
        kind,
        min,
        max,
    }
}

use MavParamType::{MAV_PARAM_TYPE_INT16 as I16, MAV_PARAM_TYPE_INT32 as I32};
use MavParamType::{MAV_PARAM_TYPE_INT8 as I8, MAV_PARAM_TYPE_REAL32 as F32};

/// Indexed by `P as usize` (checked by a test).
const DEFS: [Def; 18] = [
    // This firmware's name (`libraries/GCS_MAVLink/GCS.cpp`); older ones: SYSID_THISMAV.
    // ArduPilot uses a new value at once, armed or not (measured on its SITL).
    def(P::MavSysid, "MAV_SYSID", 1.0, I16, 1.0, 255.0),
    def(P::FrameClass, "FRAME_CLASS", 6.0, I8, 0.0, 20.0), // 6 = helicopter
    def(P::ArmingCheck, "ARMING_CHECK", 1.0, I32, 0.0, 1e9),
    def(P::DisarmDelay, "DISARM_DELAY", 10.0, I8, 0.0, 127.0),
    def(P::GuidTimeout, "GUID_TIMEOUT", 3.0, F32, 0.1, 5.0),
    def(P::RcOverrideTime, "RC_OVERRIDE_TIME", 3.0, F32, -1.0, 120.0),
    def(P::HRscRunupTime, "H_RSC_RUNUP_TIME", 10.0, I8, 0.0, 60.0),
    def(P::WpnavSpeed, "WPNAV_SPEED", 1000.0, F32, 10.0, 2000.0),
    def(P::MavGcsSysid, "MAV_GCS_SYSID", 255.0, I16, 1.0, 255.0),
    // Bit 0: accept MAVLink only from MAV_GCS_SYSID (older SYSID_ENFORCE).
    def(P::MavOptions, "MAV_OPTIONS", 0.0, I16, 0.0, 65535.0),
    def(P::WpnavSpeedUp, "WPNAV_SPEED_UP", 250.0, F32, 10.0, 1000.0),
    def(P::WpnavSpeedDn, "WPNAV_SPEED_DN", 150.0, F32, 10.0, 500.0),
    def(P::WpnavRadius, "WPNAV_RADIUS", 200.0, F32, 5.0, 1000.0),
    // AC_WPNav's default at the SITL's commit (older firmware: 100).
    def(P::WpnavAccel, "WPNAV_ACCEL", 250.0, F32, 50.0, 500.0),
    def(P::LandSpeed, "LAND_SPEED", 50.0, I16, 30.0, 200.0),
    def(P::RtlAlt, "RTL_ALT", 1500.0, I32, 200.0, 300000.0),
    def(P::AngleMax, "ANGLE_MAX", 3000.0, I16, 1000.0, 8000.0),
    // ArduPilot's range is 0..1080 deg/s with 0 meaning "no limit"; the X-Cell's tail is
    // set up for 90 deg/s, the limit guided yaw rates are clamped to.
    def(P::AtcRateYMax, "ATC_RATE_Y_MAX", 90.0, F32, 0.0, 1080.0),
];

/// Parameter values, in index order.
#[derive(Clone, Debug)]
pub struct Params {
    values: [f32; DEFS.len()],
}

impl Default for Params {
    fn default() -> Self {
        Self {
            values: DEFS.map(|d| d.default),
        }
    }
}

fn name_of(id: &mavlink::types::CharArray<16>) -> String {
    let bytes: &[u8] = &id[..];
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

impl Params {
    /// A value in ArduPilot's units.
    #[inline]
    pub fn get(&self, id: P) -> f32 {
        self.values[id as usize]
    }

    /// Sets a value (clamped to its range); false for NaN or infinity.
    pub fn set(&mut self, id: P, value: f32) -> bool {
        let d = &DEFS[id as usize];
        if !value.is_finite() {
            return false;
        }
        self.values[id as usize] = value.clamp(d.min, d.max);
        true
    }

    /// The id of an ArduPilot parameter name, if the vehicle has it.
    pub fn id(name: &str) -> Option<P> {
        DEFS.iter().find(|d| d.name == name).map(|d| d.id)
    }

    /// Sets a value by its ArduPilot name; false for an unknown name or a non-finite value.
    pub fn set_named(&mut self, name: &str, value: f32) -> bool {
        Self::id(name).is_some_and(|id| self.set(id, value))
    }

    /// WPNAV_SPEED, m/s.
    pub fn wpnav_speed_m_s(&self) -> f64 {
        self.get(P::WpnavSpeed) as f64 / 100.0
    }
    /// WPNAV_SPEED_UP, m/s.
    pub fn wpnav_speed_up_m_s(&self) -> f64 {
        self.get(P::WpnavSpeedUp) as f64 / 100.0
    }
    /// WPNAV_SPEED_DN, m/s.
    pub fn wpnav_speed_dn_m_s(&self) -> f64 {
        self.get(P::WpnavSpeedDn) as f64 / 100.0
    }
    /// WPNAV_ACCEL, m/s^2 (at least 0.1, so that a braking distance is finite).
    pub fn wpnav_accel_m_s2(&self) -> f64 {
        (self.get(P::WpnavAccel) as f64 / 100.0).max(0.1)
    }
    /// LAND_SPEED, m/s.
    pub fn land_speed_m_s(&self) -> f64 {
        self.get(P::LandSpeed) as f64 / 100.0
    }
    /// RTL_ALT, m.
    pub fn rtl_alt_m(&self) -> f64 {
        self.get(P::RtlAlt) as f64 / 100.0
    }
    /// ATC_RATE_Y_MAX, rad/s.
    pub fn yaw_rate_max_rad_s(&self) -> f64 {
        (self.get(P::AtcRateYMax) as f64).to_radians()
    }
    /// GUID_TIMEOUT, s.
    pub fn guided_timeout_s(&self) -> f64 {
        self.get(P::GuidTimeout) as f64
    }
    /// RC_OVERRIDE_TIME, s (negative: overrides never time out).
    pub fn rc_override_time_s(&self) -> f64 {
        self.get(P::RcOverrideTime) as f64
    }
    /// H_RSC_RUNUP_TIME, s.
    pub fn runup_time_s(&self) -> f64 {
        self.get(P::HRscRunupTime) as f64
    }
    /// DISARM_DELAY, s.
    pub fn disarm_delay_s(&self) -> f64 {
        self.get(P::DisarmDelay) as f64
    }
    /// MAV_GCS_SYSID.
    pub fn gcs_sysid(&self) -> f32 {
        self.get(P::MavGcsSysid)
    }
    /// MAV_OPTIONS bit 0: accept MAVLink only from MAV_GCS_SYSID.
    pub fn gcs_only(&self) -> bool {
        (self.get(P::MavOptions) as u32) & 1 != 0
    }

    pub fn len(&self) -> usize {
        DEFS.len()
    }

    pub fn is_empty(&self) -> bool {
        DEFS.is_empty()
    }

    /// PARAM_VALUE for index `i`, as PARAM_REQUEST_LIST and a read by index answer.
    pub fn value_msg(&self, i: usize) -> MavMessage {
        self.value_msg_indexed(i, i as u16)
    }

    /// PARAM_VALUE for index `i` carrying `param_index` (ArduPilot answers a read by name
    /// and echoes a PARAM_SET with index 65535, `GCS_MAVLINK::handle_param_request_read`,
    /// `AP_Param::send_param`; measured on its SITL).
    fn value_msg_indexed(&self, i: usize, param_index: u16) -> MavMessage {
        let d = &DEFS[i];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: self.values[i],
            param_count: DEFS.len() as u16,
            param_index,
            param_id: d.name.into(),
            param_type: d.kind,
        })
    }

    /// PARAM_REQUEST_READ: by name, or by index when the index is not -1.
    pub fn read(&self, m: &PARAM_REQUEST_READ_DATA) -> Option<MavMessage> {
        if m.param_index >= 0 {
            let i = Some(m.param_index as usize).filter(|&i| i < DEFS.len())?;
            return Some(self.value_msg(i));
        }
        let id = Self::id(&name_of(&m.param_id))?;
        Some(self.value_msg_indexed(id as usize, u16::MAX))
    }

    /// PARAM_SET: store and echo the (clamped) value; unknown names get no answer, as on
    /// ArduPilot.
    pub fn write(&mut self, m: &PARAM_SET_DATA) -> Option<(P, MavMessage)> {
        let id = Self::id(&name_of(&m.param_id))?;
        if !self.set(id, m.param_value) {
            return None;
        }
        Some((id, self.value_msg_indexed(id as usize, u16::MAX)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definitions_are_indexed_by_their_id() {
        for (i, d) in DEFS.iter().enumerate() {
            assert_eq!(d.id as usize, i, "{}", d.name);
            assert_eq!(Params::id(d.name), Some(d.id));
        }
        let mut p = Params::default();
        assert!(p.set_named("WPNAV_SPEED", 5000.0) && p.wpnav_speed_m_s() == 20.0);
        assert!(!p.set_named("NO_SUCH_PARAM", 1.0) && !p.set(P::WpnavAccel, f32::NAN));
    }
}
