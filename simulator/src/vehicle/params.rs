//! The PARAM protocol subset that ground stations need to connect, with the ArduCopter
//! parameters the simulated vehicle actually uses (names, units and defaults as ArduPilot).

use mavlink::dialects::ardupilotmega::*;

#[derive(Clone, Debug)]
struct Param {
    name: &'static str,
    value: f32,
    kind: MavParamType,
    min: f32,
    max: f32,
}

/// Parameter table, in index order.
#[derive(Clone, Debug)]
pub struct Params {
    list: Vec<Param>,
}

impl Default for Params {
    fn default() -> Self {
        use MavParamType::*;
        let p = |name, value, kind, min, max| Param {
            name,
            value,
            kind,
            min,
            max,
        };
        Self {
            list: vec![
                p("SYSID_THISMAV", 1.0, MAV_PARAM_TYPE_INT16, 1.0, 255.0),
                p("FRAME_CLASS", 6.0, MAV_PARAM_TYPE_INT8, 0.0, 20.0), // 6 = helicopter
                p("ARMING_CHECK", 1.0, MAV_PARAM_TYPE_INT32, 0.0, 1e9),
                p("DISARM_DELAY", 10.0, MAV_PARAM_TYPE_INT8, 0.0, 127.0),
                p("GUID_TIMEOUT", 3.0, MAV_PARAM_TYPE_REAL32, 0.1, 5.0),
                p("RC_OVERRIDE_TIME", 3.0, MAV_PARAM_TYPE_REAL32, -1.0, 120.0),
                p("H_RSC_RUNUP_TIME", 10.0, MAV_PARAM_TYPE_INT8, 0.0, 60.0),
                p("WPNAV_SPEED", 1000.0, MAV_PARAM_TYPE_REAL32, 10.0, 2000.0),
                p("MAV_GCS_SYSID", 255.0, MAV_PARAM_TYPE_INT16, 1.0, 255.0),
                // Bit 0: accept MAVLink only from MAV_GCS_SYSID (older SYSID_ENFORCE).
                p("MAV_OPTIONS", 0.0, MAV_PARAM_TYPE_INT16, 0.0, 65535.0),
                p("WPNAV_SPEED_UP", 250.0, MAV_PARAM_TYPE_REAL32, 10.0, 1000.0),
                p("WPNAV_SPEED_DN", 150.0, MAV_PARAM_TYPE_REAL32, 10.0, 500.0),
                p("WPNAV_RADIUS", 200.0, MAV_PARAM_TYPE_REAL32, 5.0, 1000.0),
                p("WPNAV_ACCEL", 100.0, MAV_PARAM_TYPE_REAL32, 50.0, 500.0),
                p("LAND_SPEED", 50.0, MAV_PARAM_TYPE_INT16, 30.0, 200.0),
                p("RTL_ALT", 1500.0, MAV_PARAM_TYPE_INT32, 200.0, 300000.0),
                p("ANGLE_MAX", 3000.0, MAV_PARAM_TYPE_INT16, 1000.0, 8000.0),
                // ArduPilot's range is 0..1080 deg/s with 0 meaning "no limit"; the X-Cell's
                // tail is set up for 90 deg/s, the limit guided yaw rates are clamped to.
                p("ATC_RATE_Y_MAX", 90.0, MAV_PARAM_TYPE_REAL32, 0.0, 1080.0),
            ],
        }
    }
}

fn name_of(id: &mavlink::types::CharArray<16>) -> String {
    let bytes: &[u8] = &id[..];
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

impl Params {
    pub fn get(&self, name: &str) -> f32 {
        self.list
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.value)
            .unwrap_or_else(|| panic!("parameter {name} is not defined"))
    }

    pub fn set(&mut self, name: &str, value: f32) -> bool {
        match self.list.iter_mut().find(|p| p.name == name) {
            Some(p) if value.is_finite() => {
                p.value = value.clamp(p.min, p.max);
                true
            }
            _ => false,
        }
    }

    pub fn len(&self) -> usize {
        self.list.len()
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// PARAM_VALUE for index `i`.
    pub fn value_msg(&self, i: usize) -> MavMessage {
        let p = &self.list[i];
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: p.value,
            param_count: self.list.len() as u16,
            param_index: i as u16,
            param_id: p.name.into(),
            param_type: p.kind,
        })
    }

    /// PARAM_REQUEST_READ: by name, or by index when the index is not -1.
    pub fn read(&self, m: &PARAM_REQUEST_READ_DATA) -> Option<MavMessage> {
        let i = if m.param_index >= 0 {
            Some(m.param_index as usize).filter(|&i| i < self.list.len())
        } else {
            let name = name_of(&m.param_id);
            self.list.iter().position(|p| p.name == name)
        }?;
        Some(self.value_msg(i))
    }

    /// PARAM_SET: store and echo the (clamped) value; unknown names get no answer, as on
    /// ArduPilot.
    pub fn write(&mut self, m: &PARAM_SET_DATA) -> Option<MavMessage> {
        let name = name_of(&m.param_id);
        let i = self.list.iter().position(|p| p.name == name)?;
        if !self.set(&name, m.param_value) {
            return None;
        }
        Some(self.value_msg(i))
    }
}
