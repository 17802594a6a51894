//! Which SIMD path a kernel takes, detected once at run time.

use core::fmt;

/// Instruction-set level of a kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Isa {
    /// Plain Rust, whatever the compiler vectorizes for the build target.
    Portable,
    /// AVX2 + FMA (256-bit).
    Avx2,
    /// AVX-512 F/BW/VL (512-bit).
    Avx512,
    /// AVX-512 with VNNI (`vpdpbusd`, u8 x i8 -> i32 dot products).
    Avx512Vnni,
}

impl Isa {
    /// The best level this CPU supports.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512bw")
                && std::is_x86_feature_detected!("avx512vl")
                && std::is_x86_feature_detected!("fma");
            if avx512 && std::is_x86_feature_detected!("avx512vnni") {
                return Isa::Avx512Vnni;
            }
            if avx512 {
                return Isa::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Whether this CPU can run code built for `self`.
    pub fn is_supported(self) -> bool {
        self <= Self::detect()
    }

    /// Every level this CPU supports, lowest first.
    pub fn supported() -> Vec<Isa> {
        [Isa::Portable, Isa::Avx2, Isa::Avx512, Isa::Avx512Vnni].into_iter().filter(|i| i.is_supported()).collect()
    }
}

impl fmt::Display for Isa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2+fma",
            Isa::Avx512 => "avx512",
            Isa::Avx512Vnni => "avx512-vnni",
        })
    }
}

/// Evicts the cache lines of `bytes` from every cache level (x86 `clflush`;
/// a no-op elsewhere). Benchmarks use it to measure a forward whose weights
/// come from DRAM, the worst case a 50 Hz loop sharing its core meets.
pub fn flush_from_cache(bytes: &[u8]) {
    #[cfg(target_arch = "x86_64")]
    {
        for line in bytes.chunks(64) {
            // SAFETY: clflush takes any readable address; SSE2 is part of x86_64.
            unsafe { core::arch::x86_64::_mm_clflush(line.as_ptr()) };
        }
        // SAFETY: plain fence, always available on x86_64.
        unsafe { core::arch::x86_64::_mm_mfence() };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = bytes;
}

/// Views any plain-data slice as bytes (for [`flush_from_cache`]).
pub(crate) fn as_bytes<T: Copy>(v: &[T]) -> &[u8] {
    // SAFETY: reading the bytes of initialized `Copy` data of the given length.
    unsafe { core::slice::from_raw_parts(v.as_ptr().cast::<u8>(), core::mem::size_of_val(v)) }
}
