//! Receiving request bodies: the byte budget they share and the rate they must keep.
//!
//! A request is read whole before it takes a render slot ([`super::render`]), so what bounds the
//! memory of bodies in flight is not the queue but this module:
//!
//! - **The receive budget** ([`ReceiveBudget`], `--receive-budget-bytes`, 512 MiB by default):
//!   the bytes of every body being received at once. A body that declares its length
//!   (`Content-Length`) reserves all of it before its first byte is read, and a request whose
//!   body does not fit is answered 503 with `Retry-After` at once; a chunked body reserves
//!   [`CHUNKED_STEP`] at a time as it arrives (or just what arrived, when a step does not fit),
//!   and is answered 503 when even that does not fit.
//!   The reservation is given back when the request is admitted to the render queue or dropped,
//!   so the bodies held at once are at most the budget plus (workers + queue) bodies.
//! - **The body rate** ([`TimedBody`]): a body must keep arriving. Its next bytes are due within
//!   `--body-timeout-secs` (10 s) of the previous ones, and on average at
//!   `--body-min-rate` (32 KiB/s) after the first `--body-timeout-secs`: at `t` seconds after the
//!   header, at least `min_rate × (t − body_timeout)` bytes have come. A 1 B/s drip is cut about
//!   `body_timeout` seconds in; a 64 MiB upload over a 10 Mbit/s link (1.25 MB/s) is never
//!   near either bound. A body cut short is answered 408 and its connection closed.

use std::pin::Pin;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll, ready};
use std::time::Duration;

use axum::body::{Body, Bytes};
use http_body::{Frame, SizeHint};
use tokio::time::{Instant, Sleep};

/// How much a body of unknown length (chunked) reserves of the budget at a time.
pub const CHUNKED_STEP: u64 = 1 << 20;

/// The bytes of request bodies being received at once, against a budget.
#[derive(Debug)]
pub struct ReceiveBudget {
    budget: u64,
    used: AtomicU64,
}

impl ReceiveBudget {
    /// A budget of `budget` bytes.
    pub fn new(budget: u64) -> Arc<Self> {
        Arc::new(ReceiveBudget { budget, used: AtomicU64::new(0) })
    }

    /// The configured budget in bytes.
    pub fn budget(&self) -> u64 {
        self.budget
    }

    /// Bytes reserved now.
    pub fn used(&self) -> u64 {
        self.used.load(Ordering::SeqCst)
    }

    fn take(&self, n: u64) -> bool {
        self.used
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |used| {
                used.checked_add(n).filter(|&u| u <= self.budget)
            })
            .is_ok()
    }

    /// Reserves `n` bytes, or nothing if they do not fit.
    pub fn reserve(self: &Arc<Self>, n: u64) -> Option<Reservation> {
        self.take(n).then(|| Reservation { budget: self.clone(), bytes: n })
    }
}

/// Bytes held of a [`ReceiveBudget`], given back on drop.
#[derive(Debug)]
pub struct Reservation {
    budget: Arc<ReceiveBudget>,
    bytes: u64,
}

impl Reservation {
    /// Reserves `n` more bytes; false (and nothing more held) if they do not fit.
    fn grow(&mut self, n: u64) -> bool {
        let ok = self.budget.take(n);
        if ok {
            self.bytes += n;
        }
        ok
    }

    /// The bytes held.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        self.budget.used.fetch_sub(self.bytes, Ordering::SeqCst);
    }
}

/// How fast a body must arrive (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BodyRate {
    /// The longest wait for a body's next bytes, and the grace before `min_rate` applies.
    pub timeout: Duration,
    /// The least average rate in bytes per second after `timeout`.
    pub min_rate: u64,
}

impl Default for BodyRate {
    fn default() -> Self {
        BodyRate { timeout: Duration::from_secs(10), min_rate: 32 << 10 }
    }
}

impl BodyRate {
    /// When the body must have sent more than `received` bytes, given that its last bytes came
    /// at `last` and it began at `start`.
    fn deadline(&self, start: Instant, last: Instant, received: u64) -> Instant {
        let credit = if self.min_rate == 0 {
            Duration::MAX
        } else {
            Duration::from_secs_f64(received as f64 / self.min_rate as f64)
        };
        let by_rate = start.checked_add(self.timeout.saturating_add(credit));
        let by_gap = last + self.timeout;
        by_rate.map_or(by_gap, |r| r.min(by_gap))
    }
}

/// Why a [`TimedBody`] stopped early; read after a body error, since the extractors that read
/// the body (multipart) wrap its errors.
#[derive(Debug, Clone, Default)]
pub struct Outcome(Arc<AtomicU8>);

/// What an [`Outcome`] says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stopped {
    /// The body came in time and within the budget.
    No,
    /// The body did not keep its rate (408).
    TimedOut,
    /// A chunked body's next step did not fit the receive budget (503).
    OverBudget,
}

impl Outcome {
    fn set(&self, s: Stopped) {
        self.0.store(s as u8, Ordering::SeqCst);
    }

    /// Why the body stopped, if it did.
    pub fn get(&self) -> Stopped {
        match self.0.load(Ordering::SeqCst) {
            1 => Stopped::TimedOut,
            2 => Stopped::OverBudget,
            _ => Stopped::No,
        }
    }
}

/// The error a [`TimedBody`] ends with (its [`Outcome`] says which).
#[derive(Debug, thiserror::Error)]
#[error("the request body stopped: {0:?}")]
pub struct BodyStopped(Stopped);

/// A request body that must keep its [`BodyRate`], and that reserves a chunked body's bytes of
/// the [`ReceiveBudget`] as they come.
pub struct TimedBody {
    inner: Body,
    rate: BodyRate,
    start: Instant,
    last: Instant,
    received: u64,
    sleep: Pin<Box<Sleep>>,
    /// Set for a body of unknown length: it grows step by step.
    growing: Option<Arc<Mutex<Reservation>>>,
    outcome: Outcome,
}

impl TimedBody {
    /// `inner` timed from now; `growing` is the reservation a chunked body grows (`None` when
    /// the whole length was reserved up front).
    pub fn new(
        inner: Body,
        rate: BodyRate,
        growing: Option<Arc<Mutex<Reservation>>>,
        outcome: Outcome,
    ) -> Self {
        let now = Instant::now();
        TimedBody {
            inner,
            rate,
            start: now,
            last: now,
            received: 0,
            sleep: Box::pin(tokio::time::sleep_until(rate.deadline(now, now, 0))),
            growing,
            outcome,
        }
    }

    fn stop(&mut self, why: Stopped) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        self.outcome.set(why);
        Poll::Ready(Some(Err(axum::Error::new(BodyStopped(why)))))
    }
}

impl http_body::Body for TimedBody {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Self::Error>>> {
        let this = self.get_mut();
        if this.outcome.get() != Stopped::No {
            return Poll::Ready(None);
        }
        match Pin::new(&mut this.inner).poll_frame(cx) {
            Poll::Ready(Some(Ok(frame))) => {
                let n = frame.data_ref().map_or(0, |d| d.len() as u64);
                if n > 0 {
                    this.received += n;
                    this.last = Instant::now();
                    if let Some(r) = &this.growing {
                        let mut r = r.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                        if r.bytes() < this.received {
                            // A whole step if it fits, else just what came.
                            let step = this.received.div_ceil(CHUNKED_STEP) * CHUNKED_STEP - r.bytes();
                            let exact = this.received - r.bytes();
                            if !r.grow(step) && !r.grow(exact) {
                                drop(r);
                                return this.stop(Stopped::OverBudget);
                            }
                        }
                    }
                    let next = this.rate.deadline(this.start, this.last, this.received);
                    this.sleep.as_mut().reset(next);
                }
                Poll::Ready(Some(Ok(frame)))
            }
            Poll::Pending => {
                ready!(this.sleep.as_mut().poll(cx));
                this.stop(Stopped::TimedOut)
            }
            other => other,
        }
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.inner.size_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_reserves_what_fits_and_gets_it_back_on_drop() {
        let b = ReceiveBudget::new(100);
        let r1 = b.reserve(60).expect("60 of 100 fits");
        assert!(b.reserve(41).is_none(), "60 + 41 is over 100");
        let mut r2 = b.reserve(40).expect("60 + 40 fits");
        assert_eq!(b.used(), 100);
        assert!(!r2.grow(1), "a full budget grows no more");
        assert_eq!((b.used(), r2.bytes()), (100, 40));
        drop(r1);
        assert!(r2.grow(60));
        assert_eq!(b.used(), 100);
        drop(r2);
        assert_eq!(b.used(), 0);
        assert!(b.reserve(u64::MAX).is_none(), "no overflow");
        assert_eq!(b.used(), 0);
    }

    #[test]
    fn the_deadline_is_the_nearer_of_the_gap_and_the_average_rate() {
        let rate = BodyRate { timeout: Duration::from_secs(10), min_rate: 1000 };
        let t0 = Instant::now();
        // Nothing yet: due by the timeout.
        assert_eq!(rate.deadline(t0, t0, 0), t0 + Duration::from_secs(10));
        // A drip: 5 bytes in 5 s, due by the rate (10 s + 5 ms), long before the gap.
        let t5 = t0 + Duration::from_secs(5);
        assert_eq!(rate.deadline(t0, t5, 5), t0 + Duration::from_millis(10_005));
        // A burst then silence: 1 MB at once buys 1000 s of average, but the gap is 10 s.
        assert_eq!(rate.deadline(t0, t0, 1_000_000), t0 + Duration::from_secs(10));
        // No minimum rate: the gap alone.
        let gap_only = BodyRate { min_rate: 0, ..rate };
        assert_eq!(gap_only.deadline(t0, t5, 5), t5 + Duration::from_secs(10));
    }

    async fn drain(mut body: TimedBody) -> (u64, Option<axum::Error>) {
        use http_body_util::BodyExt as _;
        let mut n = 0;
        while let Some(f) = body.frame().await {
            match f {
                Ok(f) => n += f.data_ref().map_or(0, |d| d.len() as u64),
                Err(e) => return (n, Some(e)),
            }
        }
        (n, None)
    }

    /// A body that sends `chunk` every `every`, `count` times.
    fn dripping(chunk: usize, every: Duration, count: usize) -> Body {
        let s = futures_util::stream::unfold(0, move |i| async move {
            if i == count {
                return None;
            }
            tokio::time::sleep(every).await;
            Some((Ok::<_, std::io::Error>(Bytes::from(vec![b'x'; chunk])), i + 1))
        });
        Body::from_stream(s)
    }

    #[tokio::test(start_paused = true)]
    async fn a_drip_is_cut_by_the_rate_and_a_steady_body_passes() {
        let rate = BodyRate { timeout: Duration::from_secs(10), min_rate: 1000 };
        // 1 byte a second: cut just after 10 s.
        let outcome = Outcome::default();
        let t = Instant::now();
        let (n, e) =
            drain(TimedBody::new(dripping(1, Duration::from_secs(1), 1000), rate, None, outcome.clone()))
                .await;
        assert!(e.is_some());
        assert_eq!(outcome.get(), Stopped::TimedOut);
        assert!((10..=11).contains(&n), "{n} bytes before the cut");
        assert!(t.elapsed() < Duration::from_secs(11), "{:?}", t.elapsed());
        // 2000 bytes a second for 30 s: passes.
        let outcome = Outcome::default();
        let (n, e) = drain(TimedBody::new(
            dripping(200, Duration::from_millis(100), 300),
            rate,
            None,
            outcome.clone(),
        ))
        .await;
        assert!(e.is_none(), "{e:?}");
        assert_eq!((n, outcome.get()), (60_000, Stopped::No));
    }

    #[tokio::test(start_paused = true)]
    async fn a_chunked_body_grows_its_reservation_until_the_budget_is_spent() {
        let budget = ReceiveBudget::new(3 * CHUNKED_STEP);
        let rate = BodyRate::default();
        let chunk = (CHUNKED_STEP / 2) as usize;
        // 2.5 steps fit.
        let outcome = Outcome::default();
        let r = budget.reserve(0).map(|r| Arc::new(Mutex::new(r)));
        let (n, e) =
            drain(TimedBody::new(dripping(chunk, Duration::from_millis(1), 5), rate, r, outcome.clone()))
                .await;
        assert!(e.is_none());
        assert_eq!(n, 5 * chunk as u64);
        assert_eq!(budget.used(), 0, "given back on drop");
        // 4 steps do not.
        let outcome = Outcome::default();
        let r = budget.reserve(0).map(|r| Arc::new(Mutex::new(r)));
        let (n, e) =
            drain(TimedBody::new(dripping(chunk, Duration::from_millis(1), 8), rate, r, outcome.clone()))
                .await;
        assert!(e.is_some());
        assert_eq!(outcome.get(), Stopped::OverBudget);
        assert_eq!(n, 6 * chunk as u64, "cut at the chunk that needed a fourth step");
        assert_eq!(budget.used(), 0);
    }
}
