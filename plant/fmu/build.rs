//! Compiles the C parts: the FMI 2.0 logger callback (`c/logger.c`, linked into the crate:
//! FMI's logger is variadic, which stable Rust cannot define) and the example FMUs' shared
//! objects (`c/quarter_car.c`, built three times: plain, with `RIGLOOP_NONSMOOTH`, and with
//! `RIGLOOP_FMI3` for the FMI 3.0 entry points), which
//! `src/example.rs` embeds and zips into FMUs at run time. No binary is committed.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=c/logger.c");
    println!("cargo:rerun-if-changed=c/quarter_car.c");
    cc::Build::new().file("c/logger.c").warnings(true).compile("rigloop_fmi2_logger");

    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let compiler = cc::Build::new().opt_level(2).pic(true).get_compiler();
    for (name, defines) in [
        ("quarter_car", &[][..]),
        ("quarter_car_ns", &["-DRIGLOOP_NONSMOOTH"][..]),
        ("quarter_car_fmi3", &["-DRIGLOOP_FMI3"][..]),
    ] {
        let so = out.join(format!("{name}.so"));
        let status = compiler
            .to_command()
            .args(["-std=c99", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra"])
            .args(defines)
            .arg("-o")
            .arg(&so)
            .arg("c/quarter_car.c")
            .arg("-lm")
            .status()
            .expect("the C compiler could not be started");
        assert!(status.success(), "compiling the example FMU {name} failed");
    }
}
