//! The per-step hot path (observer + FTC + allocation, and the simulator) does not allocate.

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
use mavftc::sitl::sim::{SimConfig, Simulator};
use mavftc::sitl::{Airframe, SurfaceVec, Vec3};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only allocations made by the thread running the steps are counted: the test harness's
    /// own threads allocate at times of their own (seen with RUST_BACKTRACE=1).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTED.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    COUNTED.with(|c| c.set(true));
    let af = Airframe::cao2019();
    let cfg = Config::default();
    let model = ControlModel::from_airframe(&af);
    let mut obs = RbfObserver::new(model, &cfg.observer);
    let mut ctrl = FtcController::new(model, cfg.ftc, FtcVariant::Robust);
    let mut alloc = Redistributed;
    let sim_cfg = SimConfig {
        disturbance: Some(DisturbanceConfig::default()),
        gyro_noise_std_rad_s: 0.001,
        seed: 3,
        ..Default::default()
    };
    let mut sim = Simulator::new(&af, &sim_cfg);
    let lim = *sim.limits_rad();
    let bounds = SurfaceBounds {
        lo_rad: -lim,
        hi_rad: lim,
    };
    let mut u = SurfaceVec::zeros();
    let mut un = Vec3::zeros();
    let dt = 1e-3;
    let mut step = |k: usize| {
        let y = sim.state().gyro_rad_s;
        let est = obs.step(
            &Sample {
                t_s: k as f64 * dt,
                gyro_rad_s: y,
                surfaces_rad: u,
            },
            dt,
        );
        let t = ctrl.step(&reference(k as f64 * dt), &y, &est, dt, &un);
        let a = alloc.allocate(&t.virtual_rad_s2, model.b(), &bounds);
        u = a.u_rad;
        un = a.unattained_rad_s2;
        sim.step(&u, dt);
    };
    for k in 0..10 {
        step(k);
    }
    let before = ALLOCS.load(Ordering::Relaxed);
    assert!(
        before > 0,
        "the counter must see the set-up's allocations on this thread"
    );
    for k in 10..5000 {
        step(k);
    }
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed) - before,
        0,
        "the step allocated"
    );
}
