//! Heap allocations during substeps, counted by a test-binary global allocator.

use crate::common::plate;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts this thread's heap allocations, so a test can show that a substep allocates nothing.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counter is a
// thread-local `Cell` with a const initialiser, which never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// A substep allocates nothing (every actuation pattern, dashpots on, external forces held).
#[test]
fn substeps_do_not_allocate() {
    // The counter sees allocations (so the check below can fail).
    let before = ALLOCATIONS.with(|c| c.get());
    let probe = std::hint::black_box(vec![0u8; 64]);
    assert!(ALLOCATIONS.with(|c| c.get()) > before);
    drop(probe);
    for kind in [
        "plunge",
        "asymmetric_plunge",
        "plunge_rotate",
        "internal_moment",
    ] {
        let mut p = plate(&[
            &format!("actuation.kind={kind}"),
            "actuation.rotation_amplitude=0.3",
            "swimmer.bending_damping=0.5",
        ]);
        let forces = vec![[1e-3, 0.0, 2e-3]; p.lattice().len()];
        p.set_external_nodal_forces(&forces).unwrap();
        p.step_fluid_step();
        let before = ALLOCATIONS.with(|c| c.get());
        for _ in 0..50 {
            p.step_fluid_step();
        }
        let after = ALLOCATIONS.with(|c| c.get());
        assert_eq!(
            after,
            before,
            "{kind}: {} allocations in 400 substeps",
            after - before
        );
    }
}
