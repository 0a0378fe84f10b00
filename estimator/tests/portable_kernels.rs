//! `RIGLOOP_PORTABLE_KERNELS=1` makes every packed `H+` run the portable kernel (the switch the
//! end-to-end kernel test uses to compare both on one machine); without it the AVX2 kernel runs
//! where the CPU has AVX2. One test per file: the switch is read once per process.

use num_complex::Complex64;
use rigloop_estimator::inverse::InverseFrf;
use rigloop_estimator::packed_inverse::{PackedInverse, PORTABLE_ENV};

#[test]
fn the_environment_switch_selects_the_portable_kernel() {
    let cpu_has_avx2 = cfg!(target_arch = "x86_64")
        && std::fs::read_to_string("/proc/cpuinfo").is_ok_and(|t| t.split_whitespace().any(|w| w == "avx2"));
    // This test binary has this one test, which sets the variable before anything reads it.
    std::env::set_var(PORTABLE_ENV, "1");
    let inv = InverseFrf { n_in: 2, n_out: 4, hp: vec![Complex64::new(1.0, -0.5); 8 * 9], condition: vec![1.0; 9] };
    // Asking for AVX2 explicitly is overruled too.
    assert!(!PackedInverse::with_kernel(inv.clone(), true).uses_avx2());
    assert!(!PackedInverse::new(inv).uses_avx2());
    if !cpu_has_avx2 {
        eprintln!("this CPU has no AVX2: the portable kernel is the only one either way");
    }
}
