//! The global cap on requests in flight, all services together: a
//! counting semaphore whose guard gives the slot back when the request
//! ends, however it ends.

use std::sync::{Condvar, Mutex};

/// A counting semaphore (the global cap on requests in flight).
pub(super) struct Semaphore {
    free: Mutex<usize>,
    cv: Condvar,
}

impl Semaphore {
    /// A semaphore with `n` slots (at least one, or nothing would run).
    pub(super) fn new(n: usize) -> Semaphore {
        Semaphore {
            free: Mutex::new(n.max(1)),
            cv: Condvar::new(),
        }
    }

    pub(super) fn acquire(&self) -> SemaphoreGuard<'_> {
        let mut n = self.free.lock().unwrap_or_else(|p| p.into_inner());
        while *n == 0 {
            n = self.cv.wait(n).unwrap_or_else(|p| p.into_inner());
        }
        *n -= 1;
        SemaphoreGuard(self)
    }
}

pub(super) struct SemaphoreGuard<'a>(&'a Semaphore);

impl Drop for SemaphoreGuard<'_> {
    fn drop(&mut self) {
        *self.0.free.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.0.cv.notify_one();
    }
}
