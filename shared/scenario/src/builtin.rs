//! The built-in scenarios: the 14 thesis cases of `docs/thesis-cases.md` with exactly those
//! names and settings (contract), and rigloop's own beyond them. Each is TOML text, so
//! `rigloop scenarios --show NAME` prints exactly what runs.

use crate::scenario::{Override, Scenario, ScenarioError};

/// One built-in scenario.
pub struct Builtin {
    /// Name (contract for the thesis cases).
    pub name: &'static str,
    /// One line for `rigloop scenarios`.
    pub description: &'static str,
    /// The scenario as TOML.
    pub toml: String,
}

const DOF1_LIN: &str = "params = { m = 100.0, c = 20.0, k = 20000.0, k_3 = 0.0 }";
const DOF1_NL: &str = "params = { m = 100.0, c = 20.0, k = 15000.0, k_3 = 5000.0 }";
const DOF2_NL: &str = "params = { ks = 10500.0, ks_3 = 31500.0, kt = 80000.0, kt_3 = 240000.0 }";
const DOF4_NL: &str =
    "params = { k1 = 4600.0, k2 = 5000.0, k3 = 55000.0, k4 = 55000.0, k1_3 = 27600.0, k2_3 = 30000.0, k3_3 = 330000.0, k4_3 = 330000.0 }";

/// A 1-DOF thesis case. The linear cases play periodically (5 settle cycles), the cubic ones
/// from rest: the convention each row's thesis result implies (`docs/thesis-cases.md`);
/// `periodic` forces periodic play on a cubic case.
fn dof1(name: &str, desc: &str, nl: bool, force: &str, gain: f64) -> String {
    dof1_played(name, desc, nl, force, gain, !nl)
}

fn dof1_played(name: &str, desc: &str, nl: bool, force: &str, gain: f64, periodic: bool) -> String {
    format!(
        r#"name = "{name}"
description = "{desc}"
dt = 0.01
samples = 1000
block = 250
seed = 1
cycle = "{cycle}"
settle_cycles = 5

[model]
preset = "sdof"
{params}

[target]
source = "simulated"
force = [{force}]

[identification]
signal = "pulse"
amplitude = 100.0
band = [0.0, 50.0]
periods = 1
mode = "simo"

[iteration]
law = "fixed-frf"
gain = {gain:?}
tolerance_pct = 10.0
criterion = "united"
max_iterations = 50
"#,
        params = if nl { DOF1_NL } else { DOF1_LIN },
        cycle = if periodic { "periodic" } else { "transient" },
    )
}

fn dof2(name: &str, desc: &str, nl: bool, force_n: f64, snr: Option<f64>, gain: f64, max: u32) -> String {
    let noise = snr.map(|s| format!("noise = {{ snr_db = {s:?}, on = \"target\" }}\n")).unwrap_or_default();
    format!(
        r#"name = "{name}"
description = "{desc}"
dt = 0.01
samples = 1000
block = 250
seed = 1
cycle = "transient"
settle_cycles = 1

[model]
preset = "quarter-car"
{params}

[target]
source = "simulated"
force = [{{ kind = "random", amplitude = {force_n:?}, band = [0.0, 50.0] }}]
{noise}
[identification]
signal = "chirp"
amplitude = 1000.0
band = [0.0, 50.0]
periods = 2
mode = "simo"

[iteration]
law = "fixed-frf"
gain = {gain:?}
tolerance_pct = 1.0
criterion = "united"
max_iterations = {max}
"#,
        params = if nl { DOF2_NL } else { "" },
    )
}

fn dof4(name: &str, desc: &str, nl: bool) -> String {
    format!(
        r#"name = "{name}"
description = "{desc}"
dt = 0.01
samples = 8192
block = 256
seed = 1
cycle = "transient"
settle_cycles = 1

[model]
preset = "half-car"
{params}

[target]
source = "simulated"
force = [{{ kind = "random", amplitude = 10000.0, band = [0.0, 50.0] }}]

[identification]
signal = "schroeder"
amplitude = 3000.0
band = [0.0, 50.0]
periods = 2
mode = "simo"

[iteration]
law = "fixed-frf"
gain = 0.6
tolerance_pct = 1.5
criterion = "per-channel"
max_iterations = 30
"#,
        params = if nl { DOF4_NL } else { "" },
    )
}

fn full_car() -> String {
    r#"name = "full-car-nl"
description = "Four-poster full vehicle (7 DOF, 4 wheel forces, 8 outputs); cubic springs reach about 60 % of the linear force at peak deflection"
dt = 0.01
samples = 8192
block = 256
seed = 1
cycle = "transient"
settle_cycles = 1

[model]
preset = "full-car"
params = { ksf = 8000.0, ksf_3 = 2.4e6, ksr = 9000.0, ksr_3 = 2.6e6, kt = 110000.0, kt_3 = 3.2e7 }

[target]
source = "simulated"
force = [{ kind = "random", amplitude = 8000.0, band = [0.0, 50.0] }]

[identification]
signal = "multisine"
amplitude = 3000.0
band = [0.0, 50.0]
periods = 2
mode = "mimo"
realisations = 4

[iteration]
law = "fixed-frf"
gain = 0.6
tolerance_pct = 1.5
criterion = "per-channel"
max_iterations = 40
"#
    .to_string()
}

/// The non-smooth quarter car: the thesis quarter car with an asymmetric damper, a compression
/// bump stop that the road engages (about 3 to 6 % of the time) and a tyre that can lift off; the
/// product default law (no law or gain set). Periodic cycles, so that the mean offset the
/// one-sided elements build up (damper jacking, the stop, lift-off) has settled in every measured
/// period, and a pulse identification, which covers the lowest lines where that offset sits (a
/// chirp hardly excites them).
fn quarter_car_ns() -> String {
    r#"name = "quarter-car-ns"
description = "Non-smooth quarter car: asymmetric damper, bump stop engaged by the road, tyre lift-off; product default law"
dt = 0.005
samples = 4000
block = 250
seed = 1
cycle = "periodic"
settle_cycles = 2

[model]
preset = "quarter-car-ns"

[target]
source = "simulated"
force = [{ kind = "random", amplitude = 5000.0, band = [0.0, 30.0] }]

[identification]
signal = "pulse"
amplitude = 1000.0
band = [0.0, 50.0]
periods = 2
mode = "simo"

[iteration]
tolerance_pct = 1.5
criterion = "per-channel"
max_iterations = 30
"#
    .to_string()
}

const RANDOM_45K: &str = r#"{ kind = "random", amplitude = 45000.0, band = [0.0, 50.0] }"#;
const CHIRP_22K: &str = r#"{ kind = "chirp", amplitude = 22000.0, band = [0.1, 10.0] }"#;
const COSINE_45K: &str = r#"{ kind = "cosine", amplitude = 45000.0, frequency = 1.0 }"#;

/// Every built-in scenario, thesis cases first.
pub fn builtins() -> Vec<Builtin> {
    let b = |name: &'static str, description: &'static str, toml: String| Builtin { name, description, toml };
    vec![
        b(
            "thesis-1dof-lin-random",
            "Thesis 6.1: linear 1-DOF, random force 45 kN, periodic",
            dof1(
                "thesis-1dof-lin-random",
                "Thesis 6.1: linear 1-DOF, random force 45 kN, periodic",
                false,
                RANDOM_45K,
                1.0,
            ),
        ),
        b(
            "thesis-1dof-nl-random",
            "Thesis 6.1: cubic 1-DOF, random force 45 kN, from rest",
            dof1(
                "thesis-1dof-nl-random",
                "Thesis 6.1: cubic 1-DOF, random force 45 kN, from rest",
                true,
                RANDOM_45K,
                1.0,
            ),
        ),
        b(
            "thesis-1dof-lin-chirp",
            "Thesis 6.1: linear 1-DOF, chirp 22 kN 0.1-10 Hz, periodic",
            dof1(
                "thesis-1dof-lin-chirp",
                "Thesis 6.1: linear 1-DOF, chirp 22 kN 0.1-10 Hz, periodic",
                false,
                CHIRP_22K,
                1.0,
            ),
        ),
        b(
            "thesis-1dof-nl-chirp",
            "Thesis 6.1: cubic 1-DOF, chirp 22 kN 0.1-10 Hz, gain 0.6, from rest",
            dof1(
                "thesis-1dof-nl-chirp",
                "Thesis 6.1: cubic 1-DOF, chirp 22 kN 0.1-10 Hz, gain 0.6, from rest",
                true,
                CHIRP_22K,
                0.6,
            ),
        ),
        b(
            "thesis-1dof-lin-cosine",
            "Thesis 6.1: linear 1-DOF, cosine 45 kN at 1 Hz, periodic",
            dof1(
                "thesis-1dof-lin-cosine",
                "Thesis 6.1: linear 1-DOF, cosine 45 kN at 1 Hz, periodic",
                false,
                COSINE_45K,
                1.0,
            ),
        ),
        b(
            "thesis-1dof-nl-cosine",
            "Thesis 6.1: cubic 1-DOF, cosine 45 kN at 1 Hz, from rest",
            dof1(
                "thesis-1dof-nl-cosine",
                "Thesis 6.1: cubic 1-DOF, cosine 45 kN at 1 Hz, from rest",
                true,
                COSINE_45K,
                1.0,
            ),
        ),
        b(
            "thesis-2dof-lin",
            "Thesis 6.2: linear quarter car, random 12 kN, gain 0.5",
            dof2(
                "thesis-2dof-lin",
                "Thesis 6.2: linear quarter car, random 12 kN, gain 0.5",
                false,
                12000.0,
                None,
                0.5,
                50,
            ),
        ),
        b(
            "thesis-2dof-nl",
            "Thesis 6.2: cubic quarter car, random 12 kN, gain 0.5",
            dof2(
                "thesis-2dof-nl",
                "Thesis 6.2: cubic quarter car, random 12 kN, gain 0.5",
                true,
                12000.0,
                None,
                0.5,
                50,
            ),
        ),
        b(
            "thesis-2dof-nl-snr12",
            "Thesis 6.2: cubic quarter car, 12 dB target noise",
            dof2(
                "thesis-2dof-nl-snr12",
                "Thesis 6.2: cubic quarter car, 12 dB target noise",
                true,
                12000.0,
                Some(12.0),
                0.5,
                50,
            ),
        ),
        b(
            "thesis-2dof-nl-snr12-smallgain",
            "Thesis 6.2: cubic quarter car, 12 dB noise, gain 0.01, 500 cycles",
            dof2(
                "thesis-2dof-nl-snr12-smallgain",
                "Thesis 6.2: cubic quarter car, 12 dB noise, gain 0.01, 500 cycles",
                true,
                12000.0,
                Some(12.0),
                0.01,
                500,
            ),
        ),
        b(
            "thesis-2dof-nl-6kn-snr12",
            "Thesis 6.2: cubic quarter car, random 6 kN, 12 dB noise",
            dof2(
                "thesis-2dof-nl-6kn-snr12",
                "Thesis 6.2: cubic quarter car, random 6 kN, 12 dB noise",
                true,
                6000.0,
                Some(12.0),
                0.5,
                50,
            ),
        ),
        b(
            "thesis-2dof-nl-snr30",
            "Thesis 6.2: cubic quarter car, 30 dB target noise",
            dof2(
                "thesis-2dof-nl-snr30",
                "Thesis 6.2: cubic quarter car, 30 dB target noise",
                true,
                12000.0,
                Some(30.0),
                0.5,
                50,
            ),
        ),
        b(
            "thesis-4dof-lin",
            "Thesis 6.3: linear half car, two random wheel forces 10 kN",
            dof4("thesis-4dof-lin", "Thesis 6.3: linear half car, two random wheel forces 10 kN", false),
        ),
        b(
            "thesis-4dof-nl",
            "Thesis 6.3: cubic half car, two random wheel forces 10 kN (default)",
            dof4("thesis-4dof-nl", "Thesis 6.3: cubic half car, two random wheel forces 10 kN (default)", true),
        ),
        b(
            "sdof-cubic-random-periodic",
            "thesis-1dof-nl-random played periodically: a response no periodic drive reaches",
            dof1_played(
                "sdof-cubic-random-periodic",
                "thesis-1dof-nl-random played periodically: a response no periodic drive reaches",
                true,
                RANDOM_45K,
                1.0,
                true,
            ),
        ),
        b("full-car-nl", "Four-poster full vehicle, cubic suspension and tyres, MIMO identification", full_car()),
        b(
            "quarter-car-ns",
            "Non-smooth quarter car: asymmetric damper, bump stop engaged by the road, tyre lift-off",
            quarter_car_ns(),
        ),
    ]
}

/// The default scenario when none is named.
pub const DEFAULT_SCENARIO: &str = "thesis-4dof-nl";

/// The built-in scenario `name`.
pub fn builtin(name: &str) -> Option<Builtin> {
    builtins().into_iter().find(|b| b.name == name)
}

/// Loads built-in `name` with overrides applied.
pub fn load_builtin(name: &str, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    let b = builtin(name).ok_or_else(|| ScenarioError::UnknownScenario(name.to_string()))?;
    Scenario::from_toml_str(&b.toml, &format!("scenario {name}"), overrides)
}
