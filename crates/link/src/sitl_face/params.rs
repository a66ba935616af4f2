//! The SITL's parameters over the MAVLink parameter protocol (read only): FTC_KP (1/s),
//! FTC_KI (1/s²), FTC_OFFB_TO (s) and FTC_REF_SCALE, as REAL32 in this order (indices 0..3).
//!
//! PARAM_REQUEST_LIST answers every parameter; PARAM_REQUEST_READ answers one, by index when
//! `index ≥ 0`, else by id, and nothing when there is no such parameter.

use super::SitlAutopilot;
use crate::dialect::MavMessage;
use crate::mapping;
use mavftc_sitl::autopilot::SitlOptions;

/// The parameter table of `opts`.
pub(super) fn table(opts: &SitlOptions) -> Vec<(&'static str, f32)> {
    vec![
        ("FTC_KP", opts.kp_1_s as f32),
        ("FTC_KI", opts.ki_1_s2 as f32),
        ("FTC_OFFB_TO", opts.offboard_timeout_s as f32),
        ("FTC_REF_SCALE", opts.scenario.reference_scale as f32),
    ]
}

impl SitlAutopilot {
    pub(super) fn param_list(&self, out: &mut Vec<MavMessage>) {
        let n = self.params.len() as u16;
        for (i, (id, v)) in self.params.iter().enumerate() {
            out.push(mapping::param_value(id, *v, i as u16, n));
        }
    }

    pub(super) fn param_read(&self, id: &str, index: i16, out: &mut Vec<MavMessage>) {
        let n = self.params.len() as u16;
        let found = if index >= 0 {
            self.params.get(index as usize).map(|p| (index as usize, p))
        } else {
            self.params.iter().enumerate().find(|(_, p)| p.0 == id)
        };
        if let Some((i, (pid, v))) = found {
            out.push(mapping::param_value(pid, *v, i as u16, n));
        }
    }
}
