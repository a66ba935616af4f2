//! Factories: the one place that turns a configured kind into the estimator, diagnoser,
//! controller or allocator that runs. The companion, the arena and the reproduction all build
//! their loops here, so a kind means the same algorithm everywhere.
//!
//! Inputs: a kind (from the parameter file or a bench method), the control model, and the
//! parameter sets of [`crate::params`], [`crate::diagnose::params`] and
//! [`crate::estimate::highgain`]. Outputs: boxed trait objects ([`FaultEstimator`],
//! [`Diagnoser`], [`Controller`], [`Allocator`]). Construction allocates; their `step`s do not.
//! Invalid parameters are an error ([`BuildError`]), never replaced by defaults.

use crate::allocate::pinv::{Prioritised, PseudoInverse, Redistributed};
use crate::allocate::Allocator;
use crate::control::ftc::{FtcController, FtcVariant};
use crate::control::Controller;
use crate::diagnose::params::{DiagnosisParams, DiagnosisParamsError};
use crate::diagnose::px4_rule::Px4AttitudeRule;
use crate::diagnose::{Diagnoser, Seed000Diagnoser};
use crate::estimate::highgain::{HighGainObserver, HighGainParams, HighGainParamsError};
use crate::estimate::rbf::RbfObserver;
use crate::estimate::FaultEstimator;
use crate::model::ControlModel;
use crate::params::{AllocatorKind, FtcParams, ParamValue, RbfParams};
use serde::{Deserialize, Serialize};

/// Which fault estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// Seed 000's RBF adaptive observer ([`RbfObserver`]).
    Rbf,
    /// Seed 001's high-gain observer ([`HighGainObserver`]).
    Highgain,
}

/// Which diagnoser runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiagnoserKind {
    /// Structured residual with the adaptive threshold, isolation and the gyro monitor
    /// ([`Seed000Diagnoser`]) on the estimator's f̂.
    Seed000,
    /// PX4's attitude-error rule ([`Px4AttitudeRule`]): no estimator needed.
    Px4Rule,
}

// Named choices: a parameter of these kinds holds no number to range-check.
impl ParamValue for EstimatorKind {}
impl ParamValue for DiagnoserKind {}

/// A loop that could not be built from its parameters.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error("high-gain observer: {0}")]
    HighGain(#[from] HighGainParamsError),
    #[error("diagnoser: {0}")]
    Diagnosis(#[from] DiagnosisParamsError),
}

/// The allocator of `kind`.
pub fn allocator(kind: AllocatorKind) -> Box<dyn Allocator> {
    match kind {
        AllocatorKind::Pinv => Box::new(PseudoInverse),
        AllocatorKind::Redistributed => Box::new(Redistributed),
        AllocatorKind::Prioritised => Box::new(Prioritised),
    }
}

/// The fault estimator of `kind` on `model`.
pub fn estimator(
    kind: EstimatorKind,
    model: ControlModel,
    rbf: &RbfParams,
    highgain: &HighGainParams,
) -> Result<Box<dyn FaultEstimator>, BuildError> {
    Ok(match kind {
        EstimatorKind::Rbf => Box::new(RbfObserver::new(model, rbf)),
        EstimatorKind::Highgain => Box::new(HighGainObserver::new(model, highgain)?),
    })
}

/// The diagnoser of `kind`; `limits_rad` are the surfaces' position limits in airframe order.
pub fn diagnoser(
    kind: DiagnoserKind,
    model: ControlModel,
    limits_rad: &[f64],
    diagnosis: &DiagnosisParams,
    rbf: &RbfParams,
) -> Result<Box<dyn Diagnoser>, BuildError> {
    Ok(match kind {
        DiagnoserKind::Seed000 => {
            Box::new(Seed000Diagnoser::new(model, limits_rad, diagnosis, rbf)?)
        }
        DiagnoserKind::Px4Rule => Box::new(Px4AttitudeRule::new(diagnosis)),
    })
}

/// The FTC law (`variant`: seed 000's robust law or the eq. 30 contrast controller).
pub fn controller(model: ControlModel, ftc: FtcParams, variant: FtcVariant) -> Box<dyn Controller> {
    Box::new(FtcController::new(model, ftc, variant))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Airframe;

    #[test]
    fn every_kind_builds_with_defaults_and_bad_parameters_are_errors() {
        let af = Airframe::cao2019();
        let m = ControlModel::from_airframe(&af);
        let limits: Vec<f64> = af.surfaces.iter().map(|s| s.limit_rad).collect();
        let (rbf, hg, dp) = (
            RbfParams::default(),
            HighGainParams::default(),
            DiagnosisParams::default(),
        );
        for k in [EstimatorKind::Rbf, EstimatorKind::Highgain] {
            assert!(estimator(k, m, &rbf, &hg).is_ok());
        }
        for k in [DiagnoserKind::Seed000, DiagnoserKind::Px4Rule] {
            assert!(diagnoser(k, m, &limits, &dp, &rbf).is_ok());
        }
        for k in [
            AllocatorKind::Pinv,
            AllocatorKind::Redistributed,
            AllocatorKind::Prioritised,
        ] {
            assert!(!allocator(k).name().is_empty());
        }
        let bad = DiagnosisParams {
            hold_s: -1.0,
            ..DiagnosisParams::default()
        };
        assert!(diagnoser(DiagnoserKind::Seed000, m, &limits, &bad, &rbf).is_err());
    }
}
