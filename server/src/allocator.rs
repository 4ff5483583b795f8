//! Giving freed memory back to the operating system.
//!
//! The service runs on the system allocator (glibc's malloc on Linux). Left to itself, glibc
//! raises its mmap and trim thresholds each time a large block is freed (up to 32 and 64 MiB),
//! and every thread arena then keeps up to 64 MiB of freed memory at its top, which only that
//! arena's next free may give back. After large uploads, decoded maps and their mip chains,
//! that was 100 to 250 MiB held by an idle process. So the service:
//!
//! - fixes the thresholds ([`configure`]): blocks of [`MMAP_THRESHOLD`] or more are mapped
//!   on their own and unmapped when freed, and an arena gives back free memory at its top once
//!   it is over [`TRIM_THRESHOLD`];
//! - asks the allocator to return the free pages of every arena ([`give_back`]) on the worker
//!   thread after a render whose uploads were at least [`GIVE_BACK_AFTER_BYTES`], once they are
//!   dropped.
//!
//! Elsewhere (not glibc) both are no-ops. The command line's `render` keeps glibc's defaults:
//! its benchmarks reuse their buffers.

/// Allocations of this size or more are mapped on their own and unmapped on free.
pub const MMAP_THRESHOLD: i32 = 4 << 20;
/// Free memory at the top of an arena beyond this is given back.
pub const TRIM_THRESHOLD: i32 = 8 << 20;
/// Uploads of at least this many bytes in one request make the worker give memory back after
/// the render.
pub const GIVE_BACK_AFTER_BYTES: usize = 1 << 20;

/// Fixes the allocator's thresholds for a long-running service (module documentation).
pub fn configure() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` takes two integers and only changes the allocator's tuning.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
    }
}

/// Returns the allocator's free memory to the system (glibc: `malloc_trim(0)`, which releases
/// the free pages of every arena, not only the top of the main heap).
pub fn give_back() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` takes no pointers and may be called from any thread at any time; it
    // only returns unused pages of the allocator's own heaps to the kernel.
    unsafe {
        libc::malloc_trim(0);
    }
}
