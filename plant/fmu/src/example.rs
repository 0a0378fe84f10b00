//! The example FMUs: rigloop's quarter cars as FMUs offering both interfaces, built
//! from `c/quarter_car.c` by this crate's build script (no binary is committed) and zipped with
//! their `modelDescription.xml` on demand (`rigloop fmu example NAME --out FILE`).
//!
//! - `quarter-car`: the thesis quarter car of the `quarter-car` preset (cubic suspension and
//!   tyre springs, the preset's parameter names and defaults);
//! - `quarter-car-ns`: the non-smooth quarter car of the `quarter-car-ns` preset (asymmetric
//!   damper, compression bump stop, optional rebound stop, a tyre that lifts off);
//! - `quarter-car-fmi3`: the `quarter-car` model as an FMI 3.0 FMU (the same C source built
//!   with `RIGLOOP_FMI3`, `binaries/x86_64-linux/quarter_car.so`, typed `<Float64>`
//!   variables); its Co-Simulation holds the input over a step, FMI 3.0 having no input
//!   derivatives.
//!
//! The first two are FMI 2.0 FMUs.
//!
//! Both take a force `f` (N) pushing the wheel down and give `z` and `zu` (m). Their parameters
//! `fail_time` and `crash_time` (default -1, off) make them return an error from that time on
//! or abort their process at it: the test hooks of rigloop's bad-FMU tests.

use crate::error::FmuError;
use std::io::Write;
use std::path::Path;

/// The names of the example FMUs.
pub const EXAMPLES: &[&str] = &["quarter-car", "quarter-car-ns", "quarter-car-fmi3"];

const QUARTER_CAR_SO: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/quarter_car.so"));
const QUARTER_CAR_NS_SO: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/quarter_car_ns.so"));
const QUARTER_CAR_FMI3_SO: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/quarter_car_fmi3.so"));

/// One parameter: name, default, unit, description.
type Param = (&'static str, f64, &'static str, &'static str);

const QUARTER_CAR_PARAMS: &[Param] = &[
    ("M", 240.0, "kg", "sprung mass"),
    ("mu", 36.0, "kg", "unsprung mass"),
    ("ks", 42_000.0, "N/m", "suspension stiffness"),
    ("cs", 980.0, "N.s/m", "suspension damping"),
    ("ks_3", 0.0, "N/m3", "suspension cubic stiffness"),
    ("kt", 320_000.0, "N/m", "tyre stiffness"),
    ("kt_3", 0.0, "N/m3", "tyre cubic stiffness"),
];

const QUARTER_CAR_NS_PARAMS: &[Param] = &[
    ("M", 240.0, "kg", "sprung mass"),
    ("mu", 36.0, "kg", "unsprung mass"),
    ("ks", 42_000.0, "N/m", "suspension stiffness"),
    ("ks_3", 0.0, "N/m3", "suspension cubic stiffness"),
    ("cs_c", 600.0, "N.s/m", "damping in compression"),
    ("cs_r", 1_400.0, "N.s/m", "damping in rebound"),
    ("kb", 420_000.0, "N/m", "bump stop stiffness"),
    ("gb", 0.015, "m", "bump stop gap (compression)"),
    ("kr", 0.0, "N/m", "rebound stop stiffness (0: none)"),
    ("gr", 0.05, "m", "rebound stop gap"),
    ("kt", 320_000.0, "N/m", "tyre stiffness (contact only while it pushes)"),
    ("ct", 0.0, "N.s/m", "tyre damping"),
    ("g", 9.81, "m/s2", "gravity (the tyre's static preload is (M + mu) g)"),
];

/// The bytes of the FMU (a zip archive) of example `name`, or `None` for an unknown name.
pub fn archive(name: &str) -> Option<Vec<u8>> {
    let (identifier, so, params, what) = match name {
        "quarter-car" => {
            ("quarter_car", QUARTER_CAR_SO, QUARTER_CAR_PARAMS, "the thesis quarter car with cubic springs")
        }
        "quarter-car-ns" => (
            "quarter_car_ns",
            QUARTER_CAR_NS_SO,
            QUARTER_CAR_NS_PARAMS,
            "a quarter car with an asymmetric damper, bump stops and a tyre that lifts off",
        ),
        "quarter-car-fmi3" => (
            "quarter_car",
            QUARTER_CAR_FMI3_SO,
            QUARTER_CAR_PARAMS,
            "the thesis quarter car with cubic springs (FMI 3.0)",
        ),
        _ => return None,
    };
    let fmi3 = name.ends_with("-fmi3");
    let (xml, platform) = if fmi3 {
        (description3(name, identifier, params, what), "x86_64-linux")
    } else {
        (description(name, identifier, params, what), "linux64")
    };
    let mut buffer = std::io::Cursor::new(Vec::new());
    {
        let mut zip = zip::ZipWriter::new(&mut buffer);
        // A fixed timestamp: the same FMU bytes on every run.
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default());
        let write = |zip: &mut zip::ZipWriter<_>, entry: &str, bytes: &[u8]| -> zip::result::ZipResult<()> {
            zip.start_file(entry, options)?;
            zip.write_all(bytes)?;
            Ok(())
        };
        write(&mut zip, "modelDescription.xml", xml.as_bytes()).ok()?;
        write(&mut zip, &format!("binaries/{platform}/{identifier}.so"), so).ok()?;
        zip.finish().ok()?;
    }
    Some(buffer.into_inner())
}

/// Writes example `name` to `out`.
pub fn write(name: &str, out: &Path) -> Result<(), FmuError> {
    let bytes = archive(name)
        .ok_or_else(|| FmuError::Missing { path: format!("example '{name}' (known: {})", EXAMPLES.join(", ")) })?;
    std::fs::write(out, bytes).map_err(|e| FmuError::Io { path: out.display().to_string(), detail: e.to_string() })
}

/// The modelDescription.xml of an example: the value references of `c/quarter_car.c`.
fn description(name: &str, identifier: &str, params: &[Param], what: &str) -> String {
    let mut v = String::new();
    let mut add = |vr: usize, line: String| {
        v.push_str(&format!("    <!-- {} -->\n{line}\n", vr + 1));
    };
    add(0, r#"    <ScalarVariable name="f" valueReference="0" causality="input" variability="continuous" description="force pushing the wheel down"><Real unit="N" start="0"/></ScalarVariable>"#.into());
    add(1, r#"    <ScalarVariable name="z" valueReference="1" causality="output" variability="continuous" initial="exact" description="sprung mass displacement"><Real unit="m" start="0"/></ScalarVariable>"#.into());
    add(2, r#"    <ScalarVariable name="zu" valueReference="2" causality="output" variability="continuous" initial="exact" description="unsprung mass displacement"><Real unit="m" start="0"/></ScalarVariable>"#.into());
    add(3, r#"    <ScalarVariable name="vz" valueReference="3" causality="local" variability="continuous" initial="exact"><Real unit="m/s" start="0"/></ScalarVariable>"#.into());
    add(4, r#"    <ScalarVariable name="vzu" valueReference="4" causality="local" variability="continuous" initial="exact"><Real unit="m/s" start="0"/></ScalarVariable>"#.into());
    add(5, r#"    <ScalarVariable name="der(z)" valueReference="5" causality="local" variability="continuous"><Real unit="m/s" derivative="2"/></ScalarVariable>"#.into());
    add(6, r#"    <ScalarVariable name="der(zu)" valueReference="6" causality="local" variability="continuous"><Real unit="m/s" derivative="3"/></ScalarVariable>"#.into());
    add(7, r#"    <ScalarVariable name="der(vz)" valueReference="7" causality="local" variability="continuous"><Real unit="m/s2" derivative="4"/></ScalarVariable>"#.into());
    add(8, r#"    <ScalarVariable name="der(vzu)" valueReference="8" causality="local" variability="continuous"><Real unit="m/s2" derivative="5"/></ScalarVariable>"#.into());
    add(9, r#"    <ScalarVariable name="fail_time" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="test hook: fmi2Error from this time on (s; negative: never)"><Real unit="s" start="-1"/></ScalarVariable>"#.into());
    add(10, r#"    <ScalarVariable name="crash_time" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="test hook: the process aborts at this time (s; negative: never)"><Real unit="s" start="-1"/></ScalarVariable>"#.into());
    for (i, (pname, start, unit, text)) in params.iter().enumerate() {
        let vr = 11 + i;
        add(
            vr,
            format!(
                r#"    <ScalarVariable name="{pname}" valueReference="{vr}" causality="parameter" variability="fixed" initial="exact" description="{text}"><Real unit="{unit}" start="{start:?}"/></ScalarVariable>"#
            ),
        );
    }
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{rigloop-example-{name}-1}}"
  description="rigloop example FMU: {what}" generationTool="rigloop-fmu"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="{identifier}" canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <ModelVariables>
{v}  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2"/>
      <Unknown index="3"/>
    </Outputs>
    <Derivatives>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
    </Derivatives>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}

/// The FMI 3.0 modelDescription.xml of an example: the value references of `c/quarter_car.c`
/// (`time` is its `VR_TIME`).
fn description3(name: &str, identifier: &str, params: &[Param], what: &str) -> String {
    let mut v = String::from(
        r#"    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="f" valueReference="0" causality="input" variability="continuous" unit="N" start="0" description="force pushing the wheel down"/>
    <Float64 name="z" valueReference="1" causality="output" variability="continuous" unit="m" description="sprung mass displacement"/>
    <Float64 name="zu" valueReference="2" causality="output" variability="continuous" unit="m" description="unsprung mass displacement"/>
    <Float64 name="vz" valueReference="3" causality="local" variability="continuous" initial="exact" unit="m/s" start="0"/>
    <Float64 name="vzu" valueReference="4" causality="local" variability="continuous" initial="exact" unit="m/s" start="0"/>
    <Float64 name="der(z)" valueReference="5" causality="local" variability="continuous" unit="m/s" derivative="1"/>
    <Float64 name="der(zu)" valueReference="6" causality="local" variability="continuous" unit="m/s" derivative="2"/>
    <Float64 name="der(vz)" valueReference="7" causality="local" variability="continuous" unit="m/s2" derivative="3"/>
    <Float64 name="der(vzu)" valueReference="8" causality="local" variability="continuous" unit="m/s2" derivative="4"/>
    <Float64 name="fail_time" valueReference="9" causality="parameter" variability="fixed" unit="s" start="-1" description="test hook: fmi3Error from this time on (s; negative: never)"/>
    <Float64 name="crash_time" valueReference="10" causality="parameter" variability="fixed" unit="s" start="-1" description="test hook: the process aborts at this time (s; negative: never)"/>
"#,
    );
    for (i, (pname, start, unit, text)) in params.iter().enumerate() {
        let vr = 11 + i;
        v.push_str(&format!(
            r#"    <Float64 name="{pname}" valueReference="{vr}" causality="parameter" variability="fixed" unit="{unit}" start="{start:?}" description="{text}"/>
"#
        ));
    }
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{{rigloop-example-{name}-1}}"
  description="rigloop example FMU: {what}" generationTool="rigloop-fmu"
  variableNamingConvention="structured">
  <ModelExchange modelIdentifier="{identifier}" canGetAndSetFMUState="false" canSerializeFMUState="false"/>
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true" providesIntermediateUpdate="false" hasEventMode="false" canGetAndSetFMUState="false" canSerializeFMUState="false"/>
  <UnitDefinitions>
    <Unit name="s"/><Unit name="N"/><Unit name="m"/><Unit name="m/s"/><Unit name="m/s2"/><Unit name="kg"/>
    <Unit name="N/m"/><Unit name="N.s/m"/><Unit name="N/m3"/>
  </UnitDefinitions>
  <ModelVariables>
{v}  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
    <Output valueReference="2"/>
    <ContinuousStateDerivative valueReference="5"/>
    <ContinuousStateDerivative valueReference="6"/>
    <ContinuousStateDerivative valueReference="7"/>
    <ContinuousStateDerivative valueReference="8"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
  </ModelStructure>
</fmiModelDescription>
"#
    )
}
