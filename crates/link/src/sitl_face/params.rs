//! The SITL's parameters over the MAVLink parameter protocol (read only): FTC_KP (1/s),
//! FTC_KI (1/s²), FTC_OFFB_TO (s) and FTC_REF_SCALE, as REAL32 in this order (indices 0..3),
//! then its output configuration as ArduPilot names it, for channels n = 1..=16 in turn:
//! `SERVOn_FUNCTION` (the ArduPilot function code of the role of the airframe surface on
//! channel n — 4 aileron, 19 elevator, 21 rudder, … — 0 for no surface), `SERVOn_MIN`,
//! `SERVOn_TRIM`, `SERVOn_MAX` (µs) and `SERVOn_REVERSED` (0/1) from the surface's servo
//! calibration (1100/1500/1900/0 for a channel without one), so that a companion reading them
//! finds the airframe's own map. Integer values travel as the float's value (as ArduPilot).
//!
//! PARAM_REQUEST_LIST answers every parameter; PARAM_REQUEST_READ answers one, by index when
//! `index ≥ 0`, else by id, and nothing when there is no such parameter.

use super::SitlAutopilot;
use crate::dialect::MavMessage;
use crate::mapping;
use mavftc_core::airframe::MAX_SERVO_CHANNEL;
use mavftc_core::channel_map::{firmware::ardupilot_code, SurfaceRole};
use mavftc_sitl::autopilot::SitlOptions;
use mavftc_sitl::Airframe;

/// The parameter table of `opts` and the output configuration of `af`.
pub(super) fn table(af: &Airframe, opts: &SitlOptions) -> Vec<(String, f32)> {
    let mut t: Vec<(String, f32)> = [
        ("FTC_KP", opts.kp_1_s),
        ("FTC_KI", opts.ki_1_s2),
        ("FTC_OFFB_TO", opts.offboard_timeout_s),
        ("FTC_REF_SCALE", opts.scenario.reference_scale),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v as f32))
    .collect();
    for n in 1..=MAX_SERVO_CHANNEL {
        let surface = af.surfaces.iter().find(|s| s.servo.channel == n);
        let function = surface
            .and_then(SurfaceRole::of_surface)
            .and_then(ardupilot_code)
            .unwrap_or(0);
        let (min, trim, max, rev) = surface.map_or((1100.0, 1500.0, 1900.0, false), |s| {
            let c = &s.servo;
            (c.min_us, c.trim_us, c.max_us, c.reversed)
        });
        for (p, v) in [
            ("FUNCTION", function as f64),
            ("MIN", min),
            ("TRIM", trim),
            ("MAX", max),
            ("REVERSED", rev as u8 as f64),
        ] {
            t.push((format!("SERVO{n}_{p}"), v as f32));
        }
    }
    t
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

#[cfg(test)]
mod tests {
    use super::*;
    use mavftc_core::channel_map::{ChannelMap, Firmware, ParamTable};

    #[test]
    fn the_output_configuration_read_back_is_the_airframes_map() {
        let af = Airframe::cao2019();
        let t: ParamTable = table(&af, &SitlOptions::default())
            .into_iter()
            .map(|(n, v)| (n, v as f64))
            .collect();
        assert_eq!(t["SERVO1_FUNCTION"], 4.0);
        assert_eq!(t["SERVO5_FUNCTION"], 21.0);
        assert_eq!(t["SERVO6_FUNCTION"], 0.0);
        let read = ChannelMap::from_params(&af.surfaces, &t, Firmware::ArduPilot).unwrap();
        assert_eq!(
            read.calibrations(),
            ChannelMap::from_airframe(&af).calibrations()
        );
    }
}
