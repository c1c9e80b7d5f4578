//! A controller written against the trait runs without a heap allocation per step: the
//! allocations of a whole run (no log) do not grow with its length. Counted by a global
//! allocator, so this test has its own binary.

use auv_core::config::{self, AnySim};
use auv_core::control::example_pd::ExamplePd;
use auv_core::vehicle::Vehicle;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the thread whose allocations are counted: the test harness's own threads
    /// allocate now and then (seen under load: 3 vs 7 in a run), and they are not the law's.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTED.try_with(|c| c.get()).unwrap_or(false) {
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

/// Allocations during `run` (the build is not counted) of the ellipse with faults and
/// current, `t_final` s, with the example controller (or the built-in law).
fn allocations(t_final: f64, example: bool) -> usize {
    allocations_with(t_final, example, false)
}

/// A law that allocates every step (to show that the count sees it).
struct Allocating;

impl auv_core::control::Controller<6, 8, auv_core::vehicle::Fossen6> for Allocating {
    fn step(
        &mut self,
        _t: f64,
        _eta: &nalgebra::SVector<f64, 6>,
        _nu: &nalgebra::SVector<f64, 6>,
        _d: &auv_core::guidance::reference::Desired<6>,
        _u_prev: &nalgebra::SVector<f64, 8>,
        _alloc: &mut auv_core::allocation::Allocation<6, 8>,
        out: &mut auv_core::control::ControlOutput<6, 8>,
    ) -> auv_core::Result<()> {
        let v = std::hint::black_box(vec![0.0_f64; 8]);
        out.u = nalgebra::SVector::from_column_slice(&v);
        Ok(())
    }
}

fn allocations_with(t_final: f64, example: bool, allocating: bool) -> usize {
    let p: serde_json::Value = serde_json::from_str(&config::presets_json()).unwrap();
    let mut faults = vec![serde_json::json!({"kind": "none"}); 8];
    faults[0] = serde_json::json!({"kind": "eq27", "onset": 1.0, "final": 0.5, "tau": 2.0});
    let v = serde_json::json!({
        "vehicle": p["vehicles"]["odin"], "thrusters": p["thrusters"]["odin"],
        "controller": p["controllers"]["backstepping_odin"],
        "trajectory": p["trajectories"]["ellipse"], "current": p["current"],
        "eta0": [0.4, 0.4, -0.4, 0.17, 0.17, 0.35], "t_final": t_final, "faults": faults,
    });
    let c = config::parse_scenario(&v.to_string()).unwrap();
    let mut sim = config::build(&c).unwrap();
    if allocating {
        if let AnySim::F6T8(s) = &mut sim {
            s.controller = Box::new(Allocating);
        }
    }
    if example {
        if let AnySim::F6T8(s) = &mut sim {
            let nominal = s.plant.scaled(c.uncertainty).unwrap();
            s.controller = Box::new(ExamplePd::new(nominal, 1.5, 1.0, c.dt));
        }
    }
    let before = ALLOCS.load(Ordering::Relaxed);
    COUNTED.with(|c| c.set(true));
    let (s, _) = sim.run(false, &|| false).unwrap();
    COUNTED.with(|c| c.set(false));
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(s.status.name(), "finished");
    n
}

#[test]
fn no_allocation_per_step() {
    for example in [true, false] {
        let (short, long) = (allocations(2.0, example), allocations(20.0, example));
        assert_eq!(
            short, long,
            "example {example}: {short} vs {long} allocations"
        );
    }
    // the count sees a law that allocates: one per step more
    let (short, long) = (
        allocations_with(2.0, false, true),
        allocations_with(20.0, false, true),
    );
    assert_eq!(long - short, 1800);
}
