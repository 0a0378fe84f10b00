//! `H+` packed for the per-cycle product `D = H+ E`: the fixed-FRF law multiplies every line of
//! every cycle by the same `H+`, so its layout is chosen once for that product.
//!
//! Lines are grouped in blocks of [`BLOCK`] consecutive lines. A block whose `H+` is exactly zero
//! on all its lines (outside the identified band, incoherent lines, failed inversions) is not
//! stored: its correction is zero whatever the error. A stored block holds, for each entry
//! `(j, i)` of `H+` in row-major order, the real parts of its lines, then their imaginary parts,
//! so the product streams `H+` once, in memory order, and runs [`BLOCK`] lines side by side.
//!
//! Every line is summed exactly as [`InverseFrf::apply`] sums it, `0 + h_0 e_0 + h_1 e_1 + ...`
//! with each complex product `(hr er - hi ei, hr ei + hi er)` in IEEE double precision without
//! fused multiply-adds, so for a finite `E` the result is bit-identical to it (a zero line gives
//! `+0` either way). On x86_64 with AVX2 the common channel counts run four lines per vector
//! instruction (same operations, same order, per lane); elsewhere a portable loop runs.

use crate::inverse::InverseFrf;
use num_complex::Complex64;

/// Lines per block of the packed layout (the AVX2 vector width in f64).
pub const BLOCK: usize = 4;

const ZERO: Complex64 = Complex64::new(0.0, 0.0);

/// `H+` packed for [`apply_in_place`](PackedInverse::apply_in_place) (see the module
/// documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct PackedInverse {
    /// Input channels (rows of `H+`).
    pub n_in: usize,
    /// Output channels (columns of `H+`).
    pub n_out: usize,
    lines: usize,
    /// First line of each stored block, ascending.
    starts: Vec<usize>,
    /// Per stored block, per entry `(j, i)`: `BLOCK` real parts, then `BLOCK` imaginary parts
    /// (lines past the last one are zero).
    h: Vec<f64>,
    /// Use the AVX2 kernel (detected at construction).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    avx2: bool,
}

impl PackedInverse {
    /// Packs `inverse`, which it consumes: the law holds `H+` once, packed.
    pub fn new(inverse: InverseFrf) -> PackedInverse {
        PackedInverse::with_kernel(inverse, avx2_available())
    }

    /// Packs `inverse` for the portable kernel (`avx2 = false`) or, where the CPU has it, the
    /// AVX2 kernel; both give the same bits (the tests compare them).
    pub fn with_kernel(inverse: InverseFrf, avx2: bool) -> PackedInverse {
        let (n_in, n_out) = (inverse.n_in, inverse.n_out);
        let m = n_in * n_out;
        let lines = inverse.lines();
        let is_zero = |b: usize| {
            let block = &inverse.hp[b * m..(b + BLOCK).min(lines) * m];
            block.iter().all(|x| x.re == 0.0 && x.im == 0.0)
        };
        let starts: Vec<usize> = (0..lines).step_by(BLOCK).filter(|b| !is_zero(*b)).collect();
        let mut h = Vec::with_capacity(starts.len() * m * 2 * BLOCK);
        for &b in &starts {
            let len = BLOCK.min(lines - b);
            let block = &inverse.hp[b * m..(b + len) * m];
            for e in 0..m {
                for l in 0..BLOCK {
                    h.push(if l < len { block[l * m + e].re } else { 0.0 });
                }
                for l in 0..BLOCK {
                    h.push(if l < len { block[l * m + e].im } else { 0.0 });
                }
            }
        }
        PackedInverse { n_in, n_out, lines, starts, h, avx2: avx2 && avx2_available() }
    }

    /// Number of lines.
    pub fn lines(&self) -> usize {
        self.lines
    }

    /// Whether [`apply_in_place`](Self::apply_in_place) runs the AVX2 kernel (for the common
    /// channel counts) rather than the portable one.
    pub fn uses_avx2(&self) -> bool {
        self.avx2
    }

    /// Number of lines whose block is stored (the lines the product computes).
    pub fn stored_lines(&self) -> usize {
        self.starts.len() * BLOCK
    }

    /// `D = H+ E` in place on channel-major spectra: `spec` holds `max(n_in, n_out)` blocks of
    /// [`lines`](Self::lines) lines; on entry block `i < n_out` is output channel `i`'s error
    /// spectrum, on return block `j < n_in` is input channel `j`'s step spectrum (the other
    /// blocks are left as they are). Allocation-free.
    ///
    /// # Panics
    /// When `spec` is shorter than `max(n_in, n_out) * lines`.
    pub fn apply_in_place(&self, spec: &mut [Complex64]) {
        let lines = self.lines;
        assert!(spec.len() >= self.n_in.max(self.n_out) * lines, "spectrum buffer too short");
        // Zero the input channels on the lines between stored blocks.
        let mut from = 0;
        for &b in self.starts.iter().chain(std::iter::once(&lines)) {
            for j in 0..self.n_in {
                spec[j * lines + from..j * lines + b].fill(ZERO);
            }
            from = (b + BLOCK).min(lines);
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            let done = match (self.n_in, self.n_out) {
                (1, 1) => self.apply_avx2::<1, 1>(spec),
                (1, 2) => self.apply_avx2::<1, 2>(spec),
                (2, 2) => self.apply_avx2::<2, 2>(spec),
                (2, 4) => self.apply_avx2::<2, 4>(spec),
                (4, 4) => self.apply_avx2::<4, 4>(spec),
                (4, 8) => self.apply_avx2::<4, 8>(spec),
                _ => false,
            };
            if done {
                return;
            }
        }
        match (self.n_in, self.n_out) {
            (1, 1) => self.apply_portable(1, 1, spec),
            (1, 2) => self.apply_portable(1, 2, spec),
            (2, 2) => self.apply_portable(2, 2, spec),
            (2, 4) => self.apply_portable(2, 4, spec),
            (4, 4) => self.apply_portable(4, 4, spec),
            (4, 8) => self.apply_portable(4, 8, spec),
            (n_in, n_out) => self.apply_portable(n_in, n_out, spec),
        }
    }

    /// The portable kernel, line by line; inlined with constant channel counts for the common
    /// shapes.
    #[inline(always)]
    fn apply_portable(&self, n_in: usize, n_out: usize, spec: &mut [Complex64]) {
        let lines = self.lines;
        let bs = n_in * n_out * 2 * BLOCK;
        let mut ev = [ZERO; crate::MAX_CHANNELS];
        for (&b, hb) in self.starts.iter().zip(self.h.chunks_exact(bs)) {
            for l in 0..BLOCK.min(lines - b) {
                let k = b + l;
                for (i, x) in ev.iter_mut().enumerate().take(n_out) {
                    *x = spec[i * lines + k];
                }
                for j in 0..n_in {
                    let mut acc = ZERO;
                    for (i, x) in ev.iter().enumerate().take(n_out) {
                        let o = (j * n_out + i) * 2 * BLOCK;
                        acc += Complex64::new(hb[o + l], hb[o + BLOCK + l]) * x;
                    }
                    spec[j * lines + k] = acc;
                }
            }
        }
    }

    /// Runs the AVX2 kernel; false when this CPU has no AVX2 (the caller then runs the portable
    /// one).
    #[cfg(target_arch = "x86_64")]
    fn apply_avx2<const NI: usize, const NO: usize>(&self, spec: &mut [Complex64]) -> bool {
        if !avx2_available() {
            return false;
        }
        // SAFETY: AVX2 is available on this CPU (checked above).
        unsafe { apply_avx2_kernel::<NI, NO>(&self.starts, &self.h, self.lines, spec) };
        true
    }
}

/// Environment variable that, set to `1`, makes every [`PackedInverse`] run the portable kernel
/// even where the CPU has AVX2: to check on one machine that both kernels give the same drives
/// (the end-to-end test does), or to rule the vector kernel out when chasing a difference.
pub const PORTABLE_ENV: &str = "RIGLOOP_PORTABLE_KERNELS";

/// True when the CPU can run the AVX2 kernel and [`PORTABLE_ENV`] does not forbid it (read once
/// per process).
fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVAILABLE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVAILABLE.get_or_init(|| {
            std::env::var_os(PORTABLE_ENV).is_none_or(|v| v != "1") && std::arch::is_x86_feature_detected!("avx2")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The AVX2 kernel: per full block, the four lines of each error channel are split into a
/// vector of real parts and one of imaginary parts, each `H+` entry's four lines multiply them
/// lane by lane exactly as the portable kernel does per line (`re = hr er - hi ei`,
/// `im = hr ei + hi er`, accumulated from zero in channel order), and the results are
/// interleaved back. A last partial block runs line by line.
///
/// # Safety
/// The CPU must support AVX2; `spec` must hold `max(NI, NO) * lines` values, `h` one packed
/// block per entry of `starts`, each start below `lines` (as [`PackedInverse`] builds them).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn apply_avx2_kernel<const NI: usize, const NO: usize>(
    starts: &[usize],
    h: &[f64],
    lines: usize,
    spec: &mut [Complex64],
) {
    use std::arch::x86_64::*;
    let bs = NI * NO * 2 * BLOCK;
    debug_assert!(spec.len() >= NI.max(NO) * lines && h.len() == starts.len() * bs);
    for (&b, hb) in starts.iter().zip(h.chunks_exact(bs)) {
        if b + BLOCK > lines {
            // The last, partial block: line by line, as the portable kernel.
            for k in b..lines {
                let l = k - b;
                let ev: [Complex64; NO] = std::array::from_fn(|i| spec[i * lines + k]);
                for j in 0..NI {
                    let mut acc = ZERO;
                    for (i, x) in ev.iter().enumerate() {
                        let o = (j * NO + i) * 2 * BLOCK;
                        acc += Complex64::new(hb[o + l], hb[o + BLOCK + l]) * x;
                    }
                    spec[j * lines + k] = acc;
                }
            }
            continue;
        }
        // Complex64 is repr(C) { re, im }: a block of lines is 2 * BLOCK consecutive f64.
        let base = spec.as_mut_ptr() as *mut f64;
        let mut er = [_mm256_setzero_pd(); NO];
        let mut ei = [_mm256_setzero_pd(); NO];
        for i in 0..NO {
            // SAFETY: lines b..b+4 of channel i are within spec (b + 4 <= lines, i < NO).
            let (a, c) = unsafe {
                let p = base.add(2 * (i * lines + b));
                (_mm256_loadu_pd(p), _mm256_loadu_pd(p.add(4)))
            };
            // a = [r0 i0 r1 i1], c = [r2 i2 r3 i3]
            let lo = _mm256_permute2f128_pd(a, c, 0x20); // [r0 i0 r2 i2]
            let hi = _mm256_permute2f128_pd(a, c, 0x31); // [r1 i1 r3 i3]
            er[i] = _mm256_unpacklo_pd(lo, hi); // [r0 r1 r2 r3]
            ei[i] = _mm256_unpackhi_pd(lo, hi); // [i0 i1 i2 i3]
        }
        for j in 0..NI {
            let mut ar = _mm256_setzero_pd();
            let mut ai = _mm256_setzero_pd();
            for i in 0..NO {
                let o = (j * NO + i) * 2 * BLOCK;
                // SAFETY: o + 8 <= bs = hb.len().
                let (hr, hi) =
                    unsafe { (_mm256_loadu_pd(hb.as_ptr().add(o)), _mm256_loadu_pd(hb.as_ptr().add(o + BLOCK))) };
                let re = _mm256_sub_pd(_mm256_mul_pd(hr, er[i]), _mm256_mul_pd(hi, ei[i]));
                let im = _mm256_add_pd(_mm256_mul_pd(hr, ei[i]), _mm256_mul_pd(hi, er[i]));
                ar = _mm256_add_pd(ar, re);
                ai = _mm256_add_pd(ai, im);
            }
            // lo = [r0 i0 r2 i2], hi = [r1 i1 r3 i3]
            let lo = _mm256_unpacklo_pd(ar, ai);
            let hi = _mm256_unpackhi_pd(ar, ai);
            // SAFETY: lines b..b+4 of channel j are within spec (j < NI); every load of this
            // block happened above, so writing in place is safe.
            unsafe {
                let p = base.add(2 * (j * lines + b));
                _mm256_storeu_pd(p, _mm256_permute2f128_pd(lo, hi, 0x20));
                _mm256_storeu_pd(p.add(4), _mm256_permute2f128_pd(lo, hi, 0x31));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator of uniform values (xorshift64*).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
        fn c(&mut self) -> Complex64 {
            Complex64::new(self.next(), self.next())
        }
    }

    #[test]
    fn the_vector_kernel_runs_where_the_cpu_has_it_unless_switched_off() {
        let inv = InverseFrf { n_in: 1, n_out: 2, hp: vec![Complex64::new(0.5, 1.0); 2 * 5], condition: vec![1.0; 5] };
        #[cfg(target_arch = "x86_64")]
        let want =
            std::arch::is_x86_feature_detected!("avx2") && std::env::var_os(PORTABLE_ENV).is_none_or(|v| v != "1");
        #[cfg(not(target_arch = "x86_64"))]
        let want = false;
        assert_eq!(PackedInverse::new(inv.clone()).uses_avx2(), want);
        assert!(!PackedInverse::with_kernel(inv, false).uses_avx2());
    }

    #[test]
    fn packed_product_is_bit_identical_to_the_line_by_line_product_with_either_kernel() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let shapes = [(1, 1), (1, 2), (2, 2), (2, 4), (4, 4), (4, 8), (3, 5), (2, 1), (8, 4)];
        for &(n_in, n_out) in &shapes {
            for lines in [1usize, 4, 33, 35] {
                let m = n_in * n_out;
                let mut hp: Vec<Complex64> = (0..lines * m).map(|_| rng.c()).collect();
                // Zero lines: a whole block (lines 4..8), part of a block (line 9), the last.
                for k in (4..8).chain([9, lines - 1]).filter(|k| *k < lines) {
                    hp[k * m..(k + 1) * m].fill(ZERO);
                }
                let inv = InverseFrf { n_in, n_out, hp, condition: vec![1.0; lines] };
                let e: Vec<Vec<Complex64>> = (0..n_out).map(|_| (0..lines).map(|_| rng.c()).collect()).collect();
                let mut want = vec![vec![ZERO; lines]; n_in];
                inv.apply(&e, &mut want);
                for avx2 in [false, true] {
                    let packed = PackedInverse::with_kernel(inv.clone(), avx2);
                    let nonzero = |b: usize| (b..(b + BLOCK).min(lines)).any(|k| inv.at(k).iter().any(|x| *x != ZERO));
                    let stored = (0..lines).step_by(BLOCK).filter(|b| nonzero(*b)).count();
                    assert_eq!(packed.stored_lines(), stored * BLOCK);
                    assert!(lines < 8 || !nonzero(4), "the test zeroes block 1");
                    let w = n_in.max(n_out);
                    let mut spec = vec![Complex64::new(f64::NAN, f64::NAN); w * lines];
                    for (i, ei) in e.iter().enumerate() {
                        spec[i * lines..(i + 1) * lines].copy_from_slice(ei);
                    }
                    packed.apply_in_place(&mut spec);
                    for (j, wj) in want.iter().enumerate() {
                        for (k, x) in wj.iter().enumerate() {
                            let got = spec[j * lines + k];
                            assert!(
                                got.re.to_bits() == x.re.to_bits() && got.im.to_bits() == x.im.to_bits(),
                                "{n_in}x{n_out} lines={lines} avx2={avx2} j={j} k={k}: {got} != {x}"
                            );
                        }
                    }
                }
            }
        }
    }
}
