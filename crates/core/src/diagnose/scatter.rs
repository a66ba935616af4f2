//! A learnt nominal scatter per axis: the exponentially weighted mean of |v| or of v² over the
//! flight, and the value in force that the detectors scale their floors by.
//!
//! Inputs per sample: the per-axis values `v` (already clipped by the caller: one excursion
//! teaches a bounded amount), the forgetting gain `a = 1 − exp(−dt/τ)`. Output: the scale in
//! force per axis, in the unit of `v`. The average starts as the plain mean of the flight so
//! far (its weight is normalised, so there is no bias towards 0 at the start); the value in
//! force is that average at once while calibrating, and otherwise rises at most by the factor
//! `rise` per call from at least `base` (an undeclared fault must not teach itself into the
//! floor faster than it is declared). Used by [`super::residual`] (RMS of f̂) and
//! [`super::gyro_step`] (mean |jump|). No allocation.

use crate::Vec3;

/// Which average: the mean of |v| (robust to heavy tails) or the RMS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Average {
    MeanAbs,
    Rms,
}

/// See the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearntScale {
    kind: Average,
    /// Exponentially weighted sum of |v| or v², not yet normalised.
    acc: Vec3,
    /// The weight that sum has gathered (→ 1).
    w: f64,
    in_force: Vec3,
}

impl LearntScale {
    pub fn new(kind: Average) -> Self {
        Self {
            kind,
            acc: Vec3::zeros(),
            w: 0.0,
            in_force: Vec3::zeros(),
        }
    }

    /// Add one sample with forgetting gain `a` ∈ (0, 1].
    pub fn add(&mut self, v: &Vec3, a: f64) {
        for i in 0..3 {
            let x = match self.kind {
                Average::MeanAbs => v[i].abs(),
                Average::Rms => v[i] * v[i],
            };
            self.acc[i] += a * (x - self.acc[i]);
        }
        self.w += a * (1.0 - self.w);
    }

    /// The average so far (zero before any sample).
    pub fn average(&self) -> Vec3 {
        if self.w <= 0.0 {
            return Vec3::zeros();
        }
        let m = self.acc / self.w;
        match self.kind {
            Average::MeanAbs => m,
            Average::Rms => m.map(f64::sqrt),
        }
    }

    /// Update the value in force: the average while `calibrating`, else the average but at
    /// most `rise` × max(the value in force, `base`).
    pub fn update(&mut self, calibrating: bool, base: f64, rise: f64) -> Vec3 {
        let avg = self.average();
        for i in 0..3 {
            self.in_force[i] = if calibrating {
                avg[i]
            } else {
                avg[i].min(self.in_force[i].max(base) * rise)
            };
        }
        self.in_force
    }

    /// The value in force.
    pub fn in_force(&self) -> Vec3 {
        self.in_force
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_start_unbiased_and_rise_is_limited() {
        let mut s = LearntScale::new(Average::Rms);
        s.add(&Vec3::new(3.0, -4.0, 0.0), 0.01);
        assert!((s.average() - Vec3::new(3.0, 4.0, 0.0)).norm() < 1e-12);
        // Not calibrating: from base 0.5 it may rise to 1.0 at most.
        assert_eq!(s.update(false, 0.5, 2.0), Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(s.update(true, 0.5, 2.0), Vec3::new(3.0, 4.0, 0.0));
        let mut m = LearntScale::new(Average::MeanAbs);
        m.add(&Vec3::new(-1.0, 2.0, 0.0), 0.5);
        m.add(&Vec3::new(3.0, 2.0, 0.0), 0.5);
        // Weights 0.5 · 0.5 and 0.5 over a total of 0.75.
        let avg = m.average();
        assert!((avg[0] - (0.25 + 1.5) / 0.75).abs() < 1e-12, "{avg:?}");
        assert!((avg[1] - 2.0).abs() < 1e-12);
    }
}
