//! Fault library: what can go wrong with a surface, a gyro axis, or as an additive moment.
//!
//! Each fault has an onset time `onset_s` (simulation time, s) and a time [`Profile`]
//! `g(t − onset)` that scales its magnitude. Up to [`MAX_FAULTS`] faults can be active at once
//! (e.g. two simultaneous gyro faults, as in seed 001).
//!
//! Surface faults act on the actuator chain (command → actuator → position → effective
//! deflection):
//! - `stuck` (lock in place): position frozen at `angle_rad`, or at its position when the
//!   fault becomes active if no angle is given; present while g > 0.5.
//! - `hard_over`: the command is replaced by the positive or negative position limit (the
//!   surface runs there at its rate limit); present while g > 0.5.
//! - `float`: the surface trails the airflow and produces no moment: effective deflection 0
//!   (and the position reads 0); present while g > 0.5.
//! - `loss_of_effectiveness` η ∈ [0, 1]: effective deflection `(1 − (1 − η) g) · position`.
//! - `bias` (misalignment) `bias_rad`: the surface sits `g · bias_rad` off its command.
//!
//! Gyro faults act on the measured rate of one axis (rad/s): `bias` (+g·b), `drift` (+g·k·τ,
//! k in rad/s², τ time since onset), `scale` (×(1 + g (s − 1))), `stuck` (frozen at the
//! value when it became active; present while g > 0.5), `noise` (+ g·σ·N(0, 1)).
//!
//! The additive fault is the paper's `E f(t)` (rad/s², body FRD), either seed 000 §5's
//! `f = [1 − sin 2t, 1 + cos 2t, 1 + sin 2t]` (`cao2019`, t measured from 0, not scaled by g
//! beyond g's on/off) or a constant vector scaled by g.

use crate::disturbance::gauss;
use crate::profile::Profile;
use crate::{SurfaceVec, Vec3};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Most faults active at once.
pub const MAX_FAULTS: usize = 4;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SurfaceFault {
    Stuck {
        #[serde(default)]
        angle_rad: Option<f64>,
    },
    HardOver {
        positive: bool,
    },
    Float,
    LossOfEffectiveness {
        eta: f64,
    },
    Bias {
        bias_rad: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum GyroFault {
    Bias { bias_rad_s: f64 },
    Drift { rate_rad_s2: f64 },
    Scale { factor: f64 },
    Stuck,
    Noise { std_rad_s: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AdditiveFault {
    Cao2019,
    Constant { f_rad_s2: [f64; 3] },
}

/// Which element fails, and how.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "unit", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    Surface { index: usize, fault: SurfaceFault },
    Gyro { axis: usize, fault: GyroFault },
    Additive { fault: AdditiveFault },
}

/// A fault with its onset and time profile. (No `deny_unknown_fields` here: serde cannot
/// combine it with `flatten`; the inner tagged enums still refuse unknown keys.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    #[serde(flatten)]
    pub fault: Fault,
    pub onset_s: f64,
    #[serde(default)]
    pub profile: Profile,
}

/// Why a fault was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultError {
    #[error("{field}: {reason}")]
    Invalid { field: &'static str, reason: String },
    #[error("all {MAX_FAULTS} fault slots are in use")]
    Full,
}

fn invalid(field: &'static str, reason: impl Into<String>) -> FaultError {
    FaultError::Invalid {
        field,
        reason: reason.into(),
    }
}

fn finite(field: &'static str, v: f64) -> Result<(), FaultError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("must be finite, got {v}")))
    }
}

impl FaultSpec {
    /// Check against the airframe: `n_surfaces` and the per-surface limits (rad); `now_s` is
    /// the current simulation time (onsets in the past are refused).
    pub fn validate(&self, limits_rad: &[f64], now_s: f64) -> Result<(), FaultError> {
        if !self.onset_s.is_finite() {
            return Err(invalid(
                "onset_s",
                format!("must be finite, got {}", self.onset_s),
            ));
        }
        if self.onset_s < now_s - 1e-9 {
            return Err(invalid(
                "onset_s",
                format!("{} s is in the past (now {now_s} s)", self.onset_s),
            ));
        }
        self.profile.validate().map_err(|r| invalid("profile", r))?;
        match self.fault {
            Fault::Surface { index, fault } => {
                let Some(&lim) = limits_rad.get(index) else {
                    return Err(invalid(
                        "index",
                        format!(
                            "unknown surface {index} (airframe has {})",
                            limits_rad.len()
                        ),
                    ));
                };
                validate_surface_fault(&fault, lim)
            }
            Fault::Gyro { axis, fault } => {
                if axis > 2 {
                    return Err(invalid(
                        "axis",
                        format!("gyro axis must be 0 (p), 1 (q) or 2 (r), got {axis}"),
                    ));
                }
                validate_gyro_fault(&fault)
            }
            Fault::Additive {
                fault: AdditiveFault::Constant { f_rad_s2 },
            } => {
                for v in f_rad_s2 {
                    finite("f_rad_s2", v)?;
                }
                Ok(())
            }
            Fault::Additive {
                fault: AdditiveFault::Cao2019,
            } => Ok(()),
        }
    }
}

/// A surface fault's values against the surface's position limit `lim` (rad): a stuck angle
/// and a bias within ±lim, an effectiveness in [0, 1].
fn validate_surface_fault(fault: &SurfaceFault, lim: f64) -> Result<(), FaultError> {
    match *fault {
        SurfaceFault::Stuck { angle_rad: Some(a) } => {
            finite("angle_rad", a)?;
            if a.abs() > lim + 1e-12 {
                return Err(invalid(
                    "angle_rad",
                    format!("{a} rad is beyond the surface limit ±{lim} rad"),
                ));
            }
        }
        SurfaceFault::LossOfEffectiveness { eta } => {
            if !(eta.is_finite() && (0.0..=1.0).contains(&eta)) {
                return Err(invalid(
                    "eta",
                    format!("effectiveness must be in [0, 1], got {eta}"),
                ));
            }
        }
        SurfaceFault::Bias { bias_rad } => {
            finite("bias_rad", bias_rad)?;
            if bias_rad.abs() > lim {
                return Err(invalid(
                    "bias_rad",
                    format!("{bias_rad} rad exceeds the surface limit ±{lim} rad"),
                ));
            }
        }
        _ => {}
    }
    Ok(())
}

/// A gyro fault's values: finite, and a noise level ≥ 0.
fn validate_gyro_fault(fault: &GyroFault) -> Result<(), FaultError> {
    match *fault {
        GyroFault::Bias { bias_rad_s } => finite("bias_rad_s", bias_rad_s),
        GyroFault::Drift { rate_rad_s2 } => finite("rate_rad_s2", rate_rad_s2),
        GyroFault::Scale { factor } => finite("factor", factor),
        GyroFault::Noise { std_rad_s } => {
            if !(std_rad_s.is_finite() && std_rad_s >= 0.0) {
                return Err(invalid(
                    "std_rad_s",
                    format!("must be finite and >= 0, got {std_rad_s}"),
                ));
            }
            Ok(())
        }
        GyroFault::Stuck => Ok(()),
    }
}

/// A fault in a slot, with the state it needs (held values of stuck faults).
#[derive(Debug, Clone, Copy)]
struct Slot {
    spec: FaultSpec,
    held: Option<f64>,
}

/// The active faults of one simulated vehicle. Fixed capacity, no allocation.
#[derive(Debug, Clone, Default)]
pub struct FaultSet {
    slots: [Option<Slot>; MAX_FAULTS],
}

impl FaultSet {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a fault (validate it first with [`FaultSpec::validate`]).
    pub fn insert(&mut self, spec: FaultSpec) -> Result<usize, FaultError> {
        let i = self
            .slots
            .iter()
            .position(Option::is_none)
            .ok_or(FaultError::Full)?;
        self.slots[i] = Some(Slot { spec, held: None });
        Ok(i)
    }

    /// Remove every fault.
    pub fn clear(&mut self) {
        self.slots = [None; MAX_FAULTS];
    }

    /// The faults that are scheduled or active, with their current profile factor g.
    pub fn iter(&self, t_s: f64) -> impl Iterator<Item = (&FaultSpec, f64)> {
        self.slots
            .iter()
            .flatten()
            .map(move |s| (&s.spec, s.spec.profile.value(t_s - s.spec.onset_s)))
    }

    pub fn is_empty(&self) -> bool {
        self.slots.iter().all(Option::is_none)
    }

    /// Apply command-side surface faults (hard-over, bias) to the commands (rad).
    pub fn apply_to_commands(&self, t_s: f64, cmd: &mut SurfaceVec, limits_rad: &SurfaceVec) {
        for s in self.slots.iter().flatten() {
            if let Fault::Surface { index, fault } = s.spec.fault {
                let g = s.spec.profile.value(t_s - s.spec.onset_s);
                match fault {
                    SurfaceFault::HardOver { positive } if g > 0.5 => {
                        cmd[index] = if positive {
                            limits_rad[index]
                        } else {
                            -limits_rad[index]
                        };
                    }
                    SurfaceFault::Bias { bias_rad } => cmd[index] += g * bias_rad,
                    _ => {}
                }
            }
        }
    }

    /// Apply position-side faults. `pos` (rad) is the actuator output and is overwritten for
    /// stuck and floating surfaces (the caller writes it back into the actuator state);
    /// returns the effective (aerodynamic) deflections.
    pub fn apply_to_positions(&mut self, t_s: f64, pos: &mut SurfaceVec) -> SurfaceVec {
        let mut eff = *pos;
        for s in self.slots.iter_mut().flatten() {
            if let Fault::Surface { index, fault } = s.spec.fault {
                let g = s.spec.profile.value(t_s - s.spec.onset_s);
                match fault {
                    SurfaceFault::Stuck { angle_rad } => {
                        if g > 0.5 {
                            let h = *s.held.get_or_insert(angle_rad.unwrap_or(pos[index]));
                            pos[index] = h;
                            eff[index] = h;
                        } else {
                            s.held = None;
                        }
                    }
                    SurfaceFault::Float if g > 0.5 => {
                        pos[index] = 0.0;
                        eff[index] = 0.0;
                    }
                    SurfaceFault::LossOfEffectiveness { eta } => {
                        eff[index] = (1.0 - (1.0 - eta) * g) * pos[index];
                    }
                    _ => {}
                }
            }
        }
        eff
    }

    /// Additive angular acceleration `E f(t)` (rad/s²).
    pub fn additive(&self, t_s: f64) -> Vec3 {
        let mut f = Vec3::zeros();
        for s in self.slots.iter().flatten() {
            if let Fault::Additive { fault } = s.spec.fault {
                let g = s.spec.profile.value(t_s - s.spec.onset_s);
                match fault {
                    AdditiveFault::Cao2019 => {
                        if g > 0.5 {
                            f += cao2019_fault(t_s);
                        }
                    }
                    AdditiveFault::Constant { f_rad_s2 } => f += Vec3::from(f_rad_s2) * g,
                }
            }
        }
        f
    }

    /// Apply gyro faults to the measured rates (rad/s).
    pub fn apply_to_gyro<R: Rng>(&mut self, t_s: f64, gyro: &mut Vec3, rng: &mut R) {
        for s in self.slots.iter_mut().flatten() {
            if let Fault::Gyro { axis, fault } = s.spec.fault {
                let tau = t_s - s.spec.onset_s;
                let g = s.spec.profile.value(tau);
                match fault {
                    GyroFault::Bias { bias_rad_s } => gyro[axis] += g * bias_rad_s,
                    GyroFault::Drift { rate_rad_s2 } => {
                        gyro[axis] += g * rate_rad_s2 * tau.max(0.0)
                    }
                    GyroFault::Scale { factor } => gyro[axis] *= 1.0 + g * (factor - 1.0),
                    GyroFault::Stuck => {
                        if g > 0.5 {
                            gyro[axis] = *s.held.get_or_insert(gyro[axis]);
                        } else {
                            s.held = None;
                        }
                    }
                    GyroFault::Noise { std_rad_s } => {
                        if g != 0.0 {
                            gyro[axis] += g * std_rad_s * gauss(rng);
                        }
                    }
                }
            }
        }
    }
}

/// Seed 000 §5 fault `f = [1 − sin 2t, 1 + cos 2t, 1 + sin 2t]` (rad/s²).
#[inline]
pub fn cao2019_fault(t_s: f64) -> Vec3 {
    let (s, c) = (2.0 * t_s).sin_cos();
    Vec3::new(1.0 - s, 1.0 + c, 1.0 + s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn limits() -> Vec<f64> {
        vec![0.4; 5]
    }

    /// `fault` from `onset_s` (s), as a step.
    fn step_at(fault: Fault, onset_s: f64) -> FaultSpec {
        FaultSpec {
            fault,
            onset_s,
            profile: Profile::Step,
        }
    }

    #[test]
    fn validation_refuses_bad_values() {
        let mk = |fault| step_at(fault, 1.0);
        let e = mk(Fault::Surface {
            index: 7,
            fault: SurfaceFault::Float,
        })
        .validate(&limits(), 0.0);
        assert!(e.unwrap_err().to_string().contains("unknown surface"));
        let e = mk(Fault::Surface {
            index: 0,
            fault: SurfaceFault::LossOfEffectiveness { eta: 1.2 },
        });
        assert!(e
            .validate(&limits(), 0.0)
            .unwrap_err()
            .to_string()
            .contains("[0, 1]"));
        let e = mk(Fault::Surface {
            index: 0,
            fault: SurfaceFault::Stuck {
                angle_rad: Some(f64::NAN),
            },
        });
        assert!(e
            .validate(&limits(), 0.0)
            .unwrap_err()
            .to_string()
            .contains("finite"));
        let e = mk(Fault::Gyro {
            axis: 3,
            fault: GyroFault::Stuck,
        });
        assert!(e.validate(&limits(), 0.0).is_err());
        let e = mk(Fault::Gyro {
            axis: 0,
            fault: GyroFault::Stuck,
        });
        assert!(e
            .validate(&limits(), 2.0)
            .unwrap_err()
            .to_string()
            .contains("past"));
    }

    #[test]
    fn stuck_holds_position_at_onset() {
        let mut fs = FaultSet::new();
        fs.insert(step_at(
            Fault::Surface {
                index: 1,
                fault: SurfaceFault::Stuck { angle_rad: None },
            },
            1.0,
        ))
        .unwrap();
        let mut pos = SurfaceVec::zeros();
        pos[1] = 0.2;
        assert_eq!(fs.apply_to_positions(0.5, &mut pos)[1], 0.2);
        pos[1] = 0.3;
        assert_eq!(fs.apply_to_positions(1.0, &mut pos)[1], 0.3);
        pos[1] = -0.1;
        let eff = fs.apply_to_positions(1.5, &mut pos);
        assert_eq!((eff[1], pos[1]), (0.3, 0.3));
    }

    #[test]
    fn loss_of_effectiveness_scales() {
        let mut fs = FaultSet::new();
        fs.insert(step_at(
            Fault::Surface {
                index: 0,
                fault: SurfaceFault::LossOfEffectiveness { eta: 0.25 },
            },
            0.0,
        ))
        .unwrap();
        let mut pos = SurfaceVec::zeros();
        pos[0] = 0.4;
        assert!((fs.apply_to_positions(0.1, &mut pos)[0] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn two_gyro_faults_at_once() {
        let mut fs = FaultSet::new();
        fs.insert(step_at(
            Fault::Gyro {
                axis: 0,
                fault: GyroFault::Bias { bias_rad_s: 0.1 },
            },
            0.0,
        ))
        .unwrap();
        fs.insert(step_at(
            Fault::Gyro {
                axis: 2,
                fault: GyroFault::Drift { rate_rad_s2: 0.01 },
            },
            1.0,
        ))
        .unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let mut g = Vec3::new(1.0, 1.0, 1.0);
        fs.apply_to_gyro(3.0, &mut g, &mut rng);
        assert!((g - Vec3::new(1.1, 1.0, 1.02)).norm() < 1e-12);
    }
}
