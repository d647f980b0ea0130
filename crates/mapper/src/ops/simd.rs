//! Run-time choice of the instruction set for the hot loops.
//!
//! The crate is compiled for each target's baseline (SSE2 on x86-64, plain
//! wasm32), so the kernels are written once as `#[inline(always)]` generic
//! code and instantiated again inside `#[target_feature]` wrappers; [`isa`]
//! says which copy the CPU can run. Every copy performs the same IEEE
//! operations in the same order (Rust never contracts `a * b + c` into an
//! FMA on its own), so apart from the matrix kernel, which asks for FMAs
//! explicitly, results do not depend on the copy chosen.

/// The widest instruction set the hot loops may use on this CPU. Wider
/// sets compare greater; each includes what the narrower ones run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The compilation target's baseline.
    Portable,
    /// x86-64 with AVX2 and FMA (16 vector registers of 8 floats).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// x86-64 with AVX-512F (32 vector registers of 16 floats).
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// The environment variable that narrows [`isa`]: `avx2` or `portable`
/// (also `avx512`, the default where the CPU has it). Read once, at the first
/// call. It exists so that one AVX-512 machine can measure the AVX2 and the
/// portable kernels in one run (`bench_cpu`); a value the CPU cannot run is
/// lowered to the widest it can, and an unknown value is ignored.
pub const ISA_ENV: &str = "MAPIT_CPU_ISA";

/// The instruction set the hot loops use: the widest this CPU has, or
/// narrower when [`ISA_ENV`] asks for it. Decided once; later calls read
/// the cached value.
#[inline]
pub fn isa() -> Isa {
    static CHOSEN: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
    *CHOSEN.get_or_init(|| {
        let widest = detect();
        match std::env::var(ISA_ENV)
            .ok()
            .as_deref()
            .and_then(Isa::from_name)
        {
            Some(asked) if asked < widest => asked,
            _ => widest,
        }
    })
}

/// The widest instruction set this CPU has.
fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("fma");
        if fma && std::arch::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if fma && std::arch::is_x86_feature_detected!("avx2") {
            return Isa::Avx2;
        }
    }
    Isa::Portable
}

impl Isa {
    /// The value of [`ISA_ENV`] that selects this instruction set.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "avx2",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => "avx512",
        }
    }

    fn from_name(name: &str) -> Option<Isa> {
        match name.trim().to_ascii_lowercase().as_str() {
            "portable" => Some(Isa::Portable),
            #[cfg(target_arch = "x86_64")]
            "avx2" => Some(Isa::Avx2),
            #[cfg(target_arch = "x86_64")]
            "avx512" => Some(Isa::Avx512),
            _ => None,
        }
    }
}

/// Runs `body` compiled for the widest instruction set [`isa`] reports.
///
/// `body` should be an `#[inline(always)]` function (or a closure calling
/// one): it is inlined into each `#[target_feature]` copy below and
/// vectorised for that copy's registers.
#[inline(always)]
pub fn dispatch<R>(body: impl FnOnce() -> R) -> R {
    match isa() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `isa()` checked that the CPU has these features.
        Isa::Avx512 => unsafe { avx512(body) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx2 => unsafe { avx2(body) },
        Isa::Portable => body(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn avx512<R>(body: impl FnOnce() -> R) -> R {
    body()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2<R>(body: impl FnOnce() -> R) -> R {
    body()
}

/// A per-thread scratch buffer of `len` floats (contents unspecified),
/// reused across calls so that large temporaries are not allocated — and
/// page-faulted in — again for every layer.
pub fn with_scratch<R>(slot: Slot, len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    use super::aligned::AlignedVec;
    use std::cell::RefCell;
    thread_local! {
        static BUFFERS: [RefCell<AlignedVec>; 2] = Default::default();
    }
    BUFFERS.with(|b| match b[slot as usize].try_borrow_mut() {
        Ok(mut v) => f(v.grow(len)),
        // Re-entered on this thread (not expected): a fresh buffer.
        Err(_) => f(AlignedVec::zeroed(len).as_mut_slice()),
    })
}

/// Which scratch buffer [`with_scratch`] hands out; users that may nest
/// take different slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The matrix product's packed `A` block.
    GemmA = 0,
    /// Attention scores.
    Scores = 1,
}
