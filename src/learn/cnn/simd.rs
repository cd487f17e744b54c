//! Runtime selection of AVX-512 or AVX2 for the element-wise passes.
//!
//! The crate is built for baseline x86-64, so the compiler vectorises plain loops with 4-lane
//! SSE2 at best. [`simd_fn!`] compiles a function's body three times, inside a
//! `#[target_feature(enable = "avx512f")]` wrapper (the body is `#[inline(always)]`, so it is
//! vectorised 16 lanes wide there), inside an `avx2,fma` one (8 lanes: CPUs without AVX-512,
//! such as AMD before Zen 4 and many cloud guests) and for the baseline, and picks one per call.

/// Defines a function whose body runs compiled for AVX-512F on CPUs that have it.
macro_rules! simd_fn {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn imp($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                #[allow(clippy::too_many_arguments)]
                fn avx512($($arg: $ty),*) $(-> $ret)? {
                    imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    imp($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: this CPU has the feature `avx512` is compiled for.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: this CPU has the features `avx2` is compiled for.
                    return unsafe { avx2($($arg),*) };
                }
            }
            imp($($arg),*)
        }
    };
}

pub(crate) use simd_fn;

/// `x` where `keep`, else `+0.0`, without a branch (so that it vectorises).
#[inline(always)]
pub(crate) fn select(keep: bool, x: f32) -> f32 {
    f32::from_bits(x.to_bits() & (keep as u32).wrapping_neg())
}

simd_fn! {
/// `acc += x`, element-wise.
pub(crate) fn add_into(acc: &mut [f32], x: &[f32]) {
    for (a, v) in acc.iter_mut().zip(x) {
        *a += v;
    }
}
}

simd_fn! {
/// `sums[r] += Σ rows[r·n .. (r+1)·n]` for each of `sums.len()` rows, in 16 lane partial sums
/// (a plain `sum()` adds sequentially and does not vectorise).
pub(crate) fn add_row_sums(rows: &[f32], n: usize, sums: &mut [f32]) {
    const L: usize = 16;
    for (row, s) in rows.chunks_exact(n).zip(sums.iter_mut()) {
        let mut acc = [0.0f32; L];
        let chunks = row.chunks_exact(L);
        let tail: f32 = chunks.remainder().iter().sum();
        for ch in chunks {
            for l in 0..L {
                acc[l] += ch[l];
            }
        }
        *s += acc.iter().sum::<f32>() + tail;
    }
}
}
