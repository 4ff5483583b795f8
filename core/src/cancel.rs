//! Cooperative cancellation: a flag the caller can raise and a deadline, checked by the core
//! once per tile and once per pass, so that a cancelled render stops using the CPU promptly.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::error::{CancelReason, Error};

/// A cancellation token. Cloning shares the flag.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    flag: Arc<AtomicBool>,
    deadline: Option<Instant>,
}

impl Cancel {
    /// A token that never fires unless [`Cancel::cancel`] is called.
    pub fn new() -> Self {
        Self::default()
    }
    /// A token that also fires at `deadline`.
    pub fn with_deadline(deadline: Instant) -> Self {
        Cancel { flag: Arc::default(), deadline: Some(deadline) }
    }
    /// Raise the flag: every render holding a clone stops at its next check.
    pub fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }
    /// Whether the token has fired, and why.
    pub fn reason(&self) -> Option<CancelReason> {
        if self.flag.load(Ordering::Relaxed) {
            return Some(CancelReason::Cancelled);
        }
        match self.deadline {
            Some(d) if Instant::now() >= d => Some(CancelReason::Deadline),
            _ => None,
        }
    }
    /// `Err(Error::Cancelled)` once the token has fired.
    pub fn check(&self) -> Result<(), Error> {
        match self.reason() {
            Some(r) => Err(Error::Cancelled(r)),
            None => Ok(()),
        }
    }
}
