//! Seeded noise helpers shared by the core's tests and the simulator.
//!
//! Input: a caller-owned RNG (seeded by the caller; nothing here reads entropy or a clock).

use rand::Rng;

/// One standard normal sample (Box–Muller, one of the pair).
#[inline]
pub fn gauss<R: Rng>(rng: &mut R) -> f64 {
    let u1: f64 = rng.gen_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
