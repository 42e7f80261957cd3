//! Timing shared by the speed examples (included with `#[path]`: a file directly in
//! `examples/` would be taken for an example of its own).

use std::time::Instant;

/// Mean seconds of `f` over `reps` runs after one warm-up run.
pub fn mean_seconds<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    let _ = f();
    let t0 = Instant::now();
    for _ in 0..reps {
        let _ = f();
    }
    t0.elapsed().as_secs_f64() / reps as f64
}
