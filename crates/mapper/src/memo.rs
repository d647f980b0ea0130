//! The value made for the last key asked for, kept until another key is
//! asked for. What the model derives from the input's size alone (the
//! resampled positional embedding, and on the GPU its buffer) is made once
//! per size this way: a run predicts photos of one size, and a second
//! entry would only hold memory for sizes seen once.

use std::sync::{Mutex, MutexGuard, PoisonError};

/// The last `(key, value)` made, shared by the threads that predict.
#[derive(Debug)]
pub(crate) struct Memo<K, V>(Mutex<Option<(K, V)>>);

impl<K, V> Default for Memo<K, V> {
    fn default() -> Self {
        Self(Mutex::new(None))
    }
}

impl<K: Clone, V: Clone> Clone for Memo<K, V> {
    fn clone(&self) -> Self {
        Self(Mutex::new(self.lock().clone()))
    }
}

impl<K, V> Memo<K, V> {
    fn lock(&self) -> MutexGuard<'_, Option<(K, V)>> {
        // A panic while the lock was held leaves at worst a complete older
        // entry: the memo stays usable.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl<K: PartialEq, V: Clone> Memo<K, V> {
    /// The value for `key`: the kept one, or `make()`'s, which is kept in
    /// its place (a failed `make` keeps nothing new).
    pub(crate) fn get_or_make<E>(
        &self,
        key: K,
        make: impl FnOnce() -> Result<V, E>,
    ) -> Result<V, E> {
        let mut last = self.lock();
        if let Some((k, v)) = &*last {
            if *k == key {
                return Ok(v.clone());
            }
        }
        let v = make()?;
        *last = Some((key, v.clone()));
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_last_key_only_and_nothing_that_failed() {
        let memo = Memo::<u32, String>::default();
        let mut made = 0;
        let mut get = |k: u32| {
            memo.get_or_make(k, || {
                made += 1;
                Ok::<_, ()>(format!("v{k}"))
            })
            .unwrap()
        };
        assert_eq!((get(1), get(1)), ("v1".into(), "v1".into()));
        assert_eq!((get(2), get(1)), ("v2".into(), "v1".into()));
        assert_eq!(made, 3, "1, then 2, then 1 again");
        assert_eq!(memo.get_or_make(3, || Err("no")), Err("no"));
        assert_eq!(
            memo.clone().get_or_make(1, || Err("kept")),
            Ok("v1".into()),
            "a failure keeps the last value, and a clone has it"
        );
    }
}
