//! Step-cost benchmarks (plain harness: prints its numbers; run `cargo bench --bench core_step`).
//!
//! 1. One observer (RBF, default N) + FTC (eq. 23/25) + allocation step: ns per step.
//! 2. SITL physics (plant RK4 + real actuators + faults + disturbance + noise): steps/s.
//!
//! Each figure is the median of 7 timed batches after a warm-up batch.

use mavftc::allocate::pinv::Redistributed;
use mavftc::allocate::{Allocator, SurfaceBounds};
use mavftc::config::Config;
use mavftc::control::ftc::{FtcController, FtcVariant};
use mavftc::control::Controller;
use mavftc::estimate::rbf::RbfObserver;
use mavftc::estimate::{FaultEstimator, Sample};
use mavftc::model::ControlModel;
use mavftc::reproduce::cao2019::reference;
use mavftc::sitl::disturbance::DisturbanceConfig;
use mavftc::sitl::fault::{AdditiveFault, Fault, FaultSpec, SurfaceFault};
use mavftc::sitl::profile::Profile;
use mavftc::sitl::sim::{SimConfig, Simulator};
use mavftc::sitl::{Airframe, SurfaceVec, Vec3};
use std::hint::black_box;
use std::time::Instant;

fn median_ns_per_iter(iters: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut runs = Vec::new();
    for batch in 0..8 {
        let t0 = Instant::now();
        for k in 0..iters {
            f(batch * iters + k);
        }
        let ns = t0.elapsed().as_nanos() as f64 / iters as f64;
        if batch > 0 {
            runs.push(ns);
        }
    }
    runs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    runs[runs.len() / 2]
}

fn main() {
    let af = Airframe::cao2019();
    let cfg = Config::default();
    let model = ControlModel::from_airframe(&af);
    let dt = 1e-3;

    // 1. Observer + FTC + allocation, fed by precomputed samples (so the SITL is not timed).
    let mut sim = Simulator::new(
        &af,
        &SimConfig {
            disturbance: Some(DisturbanceConfig::default()),
            seed: 1,
            ..Default::default()
        },
    );
    let _ = sim.inject(FaultSpec {
        fault: Fault::Additive {
            fault: AdditiveFault::Cao2019,
        },
        onset_s: 0.0,
        profile: Profile::Step,
    });
    let n = 20_000;
    let mut ys = Vec::with_capacity(n);
    for _ in 0..n {
        ys.push(sim.step(&SurfaceVec::zeros(), dt).gyro_rad_s);
    }
    let mut obs = RbfObserver::new(model, &cfg.observer);
    let mut ctrl = FtcController::new(model, cfg.ftc, FtcVariant::Robust);
    let mut alloc = Redistributed;
    let lim = *sim.limits_rad();
    let bounds = SurfaceBounds {
        lo_rad: -lim,
        hi_rad: lim,
    };
    let mut u = SurfaceVec::zeros();
    let mut un = Vec3::zeros();
    let refs: Vec<_> = (0..n).map(|k| reference(k as f64 * dt)).collect();
    let ns_obs = median_ns_per_iter(n, |k| {
        let i = k % n;
        let est = obs.step(
            &Sample {
                t_s: k as f64 * dt,
                gyro_rad_s: ys[i],
                surfaces_rad: u,
            },
            dt,
        );
        black_box(&est);
    });
    let ns_all = median_ns_per_iter(n, |k| {
        let i = k % n;
        let est = obs.step(
            &Sample {
                t_s: k as f64 * dt,
                gyro_rad_s: ys[i],
                surfaces_rad: u,
            },
            dt,
        );
        let t = ctrl.step(&refs[i], &ys[i], &est, dt, &un);
        let a = alloc.allocate(&t.virtual_rad_s2, model.b(), &bounds);
        u = black_box(a.u_rad);
        un = a.unattained_rad_s2;
    });
    println!(
        "observer step (RBF, N = {}):                  {:8.1} ns",
        obs.nodes(),
        ns_obs
    );
    println!(
        "observer + FTC + redistributed allocation:    {:8.1} ns  (target <= 1000 ns)",
        ns_all
    );

    // 2. SITL physics.
    for (name, dist, noise, fault) in [
        ("plant + real actuators", false, 0.0, false),
        (
            "+ disturbance + gyro noise + stuck surface",
            true,
            0.002,
            true,
        ),
    ] {
        let mut sim = Simulator::new(
            &af,
            &SimConfig {
                disturbance: dist.then(DisturbanceConfig::default),
                gyro_noise_std_rad_s: noise,
                seed: 2,
                ..Default::default()
            },
        );
        if fault {
            let _ = sim.inject(FaultSpec {
                fault: Fault::Surface {
                    index: 4,
                    fault: SurfaceFault::Stuck { angle_rad: None },
                },
                onset_s: 0.0,
                profile: Profile::Step,
            });
        }
        let mut cmd = SurfaceVec::zeros();
        let ns = median_ns_per_iter(200_000, |k| {
            cmd[0] = if k % 2000 < 1000 { 0.05 } else { -0.05 };
            black_box(sim.step(&cmd, dt));
        });
        println!(
            "SITL physics step, {name:44} {:8.1} ns = {:.2e} steps/s (target >= 5e6)",
            ns,
            1e9 / ns
        );
    }
}
