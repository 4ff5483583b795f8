//! Which CPU kernels run: the AVX2 ones where the CPU has AVX2, else the scalar ones; every
//! kernel choice in the core asks [`avx2`], so this is the one place that decides.
//!
//! The AVX2 kernels compute the same values as the scalar ones, bit for bit. To check that (or
//! to time the scalar paths) on a machine with AVX2, force the scalar kernels: in a process with
//! `TESSEL_CPU=scalar` in its environment, or from a test with [`force_scalar`].

use std::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
const AVX2: u8 = 1;
const SCALAR: u8 = 2;

static KERNELS: AtomicU8 = AtomicU8::new(UNKNOWN);

/// Whether the AVX2 kernels run.
#[inline]
pub fn avx2() -> bool {
    match KERNELS.load(Ordering::Relaxed) {
        AVX2 => true,
        SCALAR => false,
        _ => detect(),
    }
}

#[cold]
fn detect() -> bool {
    let scalar = std::env::var_os("TESSEL_CPU").is_some_and(|v| v == "scalar");
    #[cfg(target_arch = "x86_64")]
    let has = !scalar && std::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let has = {
        let _ = scalar;
        false
    };
    KERNELS.store(if has { AVX2 } else { SCALAR }, Ordering::Relaxed);
    has
}

/// Forces the scalar kernels (`true`) or goes back to what the CPU and environment say
/// (`false`). Process-wide: a test that uses it should have its test binary to itself.
pub fn force_scalar(on: bool) {
    KERNELS.store(if on { SCALAR } else { UNKNOWN }, Ordering::Relaxed);
}
