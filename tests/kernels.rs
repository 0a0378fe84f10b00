//! The correction's vector (AVX2) and portable kernels give bit-identical drives end to end:
//! every built-in fixed-FRF shape (1x1, 1x2, 2x4, 4x8 channels) is run by `rigloop solo` once as
//! the CPU allows and once with `RIGLOOP_PORTABLE_KERNELS=1`, and the drive digests must agree. On
//! a CPU without AVX2 both runs take the portable kernel and the test checks only determinism
//! (it says so on stderr). The unit tests of `packed_inverse` compare the kernels line by line;
//! this checks that nothing between them and the drive file tells them apart.

use std::process::Command;

mod support;
use support::{assert_finished, json, rigloop};

const PORTABLE_ENV: &str = "RIGLOOP_PORTABLE_KERNELS";

fn digest(scenario: &str, portable: bool) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let mut c = Command::new(rigloop());
    c.args(["solo", "--scenario", scenario, "--json", "--quiet", "--out"]).arg(dir.path());
    if portable {
        c.env(PORTABLE_ENV, "1");
    } else {
        c.env_remove(PORTABLE_ENV);
    }
    let o = c.output().unwrap();
    assert_finished(&o, scenario);
    let j = json(&o);
    assert_eq!(j["law"], "fixed-frf", "{scenario} no longer runs the packed fixed-FRF law");
    let d = j["drive_digest"].clone();
    assert_eq!(d.as_str().map(str::len), Some(64), "{scenario}: {j}");
    d
}

#[test]
fn vector_and_portable_kernels_give_the_same_drives() {
    let avx2 = std::fs::read_to_string("/proc/cpuinfo").is_ok_and(|t| t.split_whitespace().any(|w| w == "avx2"));
    if !avx2 {
        eprintln!("this CPU has no AVX2: both runs take the portable kernel");
    }
    for scenario in ["thesis-1dof-lin-random", "thesis-2dof-nl", "thesis-4dof-nl", "full-car-nl"] {
        assert_eq!(digest(scenario, false), digest(scenario, true), "{scenario}: the kernels' drives differ");
    }
}
