//! Debounce timers shared by the detectors and the supervisor.
//!
//! Inputs: a boolean condition per step and the step `dt_s` (s). Outputs: how long the
//! condition has held (s) and whether a hold time has been reached. Hold times are compared
//! with a tolerance of [`TIME_EPS_S`] (sums of `dt_s` carry rounding). No allocation, no state
//! of their own: the caller owns the timers.

use super::params::TIME_EPS_S;

/// How long a condition has held, counting this step: `timer_s + dt_s` while `cond` holds,
/// else 0 (s).
#[inline]
pub fn held_for(timer_s: f64, cond: bool, dt_s: f64) -> f64 {
    if cond {
        timer_s + dt_s
    } else {
        0.0
    }
}

/// Release of a debounced detection: `below_s` counts how long `low` (the signal below its
/// exit level) has held, and is zeroed when it does not. True once it has held `clear_s`.
#[inline]
pub fn release_after(below_s: &mut f64, low: bool, clear_s: f64, dt_s: f64) -> bool {
    if low {
        *below_s += dt_s;
        *below_s >= clear_s - TIME_EPS_S
    } else {
        *below_s = 0.0;
        false
    }
}

/// A debounced decision with hysteresis: `detected` is set (and `below_s` zeroed) when `enter`
/// (the signal above its level for its hold time); once set, it is released by
/// [`release_after`] when `low` has held `clear_s`.
#[inline]
pub fn latch(
    detected: &mut bool,
    below_s: &mut f64,
    enter: bool,
    low: bool,
    clear_s: f64,
    dt_s: f64,
) {
    if !*detected && enter {
        *detected = true;
        *below_s = 0.0;
    } else if *detected && release_after(below_s, low, clear_s, dt_s) {
        *detected = false;
    }
}
