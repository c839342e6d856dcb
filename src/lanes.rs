//! Batches of struct-of-arrays "lanes" for the hot kernels (the pair pass's touching contacts,
//! the bond pass's parallel bonds).
//!
//! A kernel gathers a batch of items into a *stage* — one fixed array per quantity, one lane
//! per item — and runs its arithmetic as straight loops over the lanes, which the compiler
//! turns into vector code. Branches inside the loops are selects: both sides are computed and
//! each lane keeps its own. The loops are compiled twice, portable (SSE2 on x86-64) and with
//! AVX2, and the wider one is taken where the CPU has it (checked at run time, so the build
//! needs no target flags). Kernels keep the scalar code's IEEE operations in its order (no
//! fused multiply–add, no reassociation), so both widths give the scalar results bit for bit.

/// Declares a stage: `[f64; N]` per listed quantity, plus `used` (lanes filled) and `item`
/// (per lane, the index of what it holds), a `Default` and `pad()`.
macro_rules! stage {
    ($(#[$sdoc:meta])* $vis:vis struct $stage:ident[$n:expr] { $($(#[$doc:meta])* $($name:ident),+;)+ }) => {
        $(#[$sdoc])*
        $vis struct $stage {
            $($(#[$doc])* $(pub $name: [f64; $n],)+)+
            /// Lanes filled; after [`Self::pad`] the rest repeat lane 0 and are not written back.
            pub used: usize,
            /// Per lane: the index of the item it holds (a contact state, a bond).
            pub item: [usize; $n],
        }
        impl Default for $stage {
            fn default() -> Self {
                $stage { $($($name: [0.0; $n],)+)+ used: 0, item: [0; $n] }
            }
        }
        $crate::lanes::pooled!($stage);
        impl $stage {
            /// Fills the unused lanes with lane 0's values, so they compute finite numbers
            /// that nobody reads.
            pub fn pad(&mut self) {
                let used = self.used;
                $($(let v = self.$name[0]; self.$name[used..].fill(v);)+)+
            }
        }
    };
}
pub(crate) use stage;

/// Implements [`Pooled`] for a type with a thread-local pool of its own.
macro_rules! pooled {
    ($t:ty) => {
        impl $crate::lanes::Pooled for $t {
            fn pool<R>(f: impl FnOnce(&mut Vec<Box<Self>>) -> R) -> Option<R> {
                thread_local! {
                    static POOL: std::cell::RefCell<Vec<Box<$t>>> = const { std::cell::RefCell::new(Vec::new()) };
                }
                POOL.try_with(|p| f(&mut p.borrow_mut())).ok()
            }
        }
    };
}
pub(crate) use pooled;

/// A scratch value kept by each thread between uses ([`Reused`]).
pub(crate) trait Pooled: Default + 'static {
    /// Runs `f` on this thread's pool (None while the thread is being torn down).
    fn pool<R>(f: impl FnOnce(&mut Vec<Box<Self>>) -> R) -> Option<R>;
}

/// A stage (or other scratch) taken from this thread's pool and given back when dropped: a
/// stage is tens of kB, and allocating and zeroing one per block and step cost more than the
/// small chamber's whole gather (it also flushed L1). What a reused stage still holds is never
/// read: a batch fills its lanes and pads the rest before its loops run.
pub(crate) struct Reused<T: Pooled>(Option<Box<T>>);

impl<T: Pooled> Reused<T> {
    pub(crate) fn take() -> Self {
        Reused(Some(T::pool(|p| p.pop()).flatten().unwrap_or_default()))
    }
}

impl<T: Pooled> std::ops::Deref for Reused<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.0.as_deref().expect("taken until dropped")
    }
}

impl<T: Pooled> std::ops::DerefMut for Reused<T> {
    fn deref_mut(&mut self) -> &mut T {
        self.0.as_deref_mut().expect("taken until dropped")
    }
}

impl<T: Pooled> Drop for Reused<T> {
    fn drop(&mut self) {
        if let Some(b) = self.0.take() {
            T::pool(|p| p.push(b));
        }
    }
}

/// Defines `fn $name(args)`: the kernel `$kernel(args)` (an `#[inline(always)]` fn of straight
/// lane loops) run with AVX2 where the CPU has it, portable otherwise.
macro_rules! widest {
    ($name:ident = $kernel:ident($($arg:ident: $ty:ty),*)) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) {
                    $kernel($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2 (checked just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            $kernel($($arg),*)
        }
    };
}
pub(crate) use widest;

/// Asks the CPU to bring every cache line of `run` towards L1 (a hint: no effect on results,
/// nothing on other architectures). The kernels call it on the next batch's arrays, which the
/// hardware prefetcher does not follow when a batch reads from dozens of arrays at once.
#[inline(always)]
pub(crate) fn prefetch<T>(run: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        let bytes = std::mem::size_of_val(run);
        let start = run.as_ptr() as *const i8;
        let mut offset = 0;
        while offset < bytes {
            // SAFETY: a prefetch reads nothing architecturally and cannot fault; the address
            // is inside `run` anyway.
            unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(start.add(offset)) };
            offset += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = run;
}
