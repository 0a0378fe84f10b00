//! The example FMUs through the library alone: validation against their descriptions (each
//! refusal naming the role and the variable), both interfaces agreeing, every play from the
//! initial state, and an injected error reported with the FMU's message.

use rigloop_fmu::{FmuError, FmuPlant, Interface, PlantConfig, Role};
use std::sync::Arc;

fn config(path: &std::path::Path, interface: Option<Interface>) -> PlantConfig {
    PlantConfig {
        path: path.to_path_buf(),
        inputs: vec!["f".into()],
        outputs: vec!["z".into(), "zu".into()],
        parameters: [("kt_3".to_string(), 240_000.0)].into_iter().collect(),
        interface,
    }
}

fn play(plant: &Arc<FmuPlant>, drive: &[f64]) -> Vec<f64> {
    let mut sim = plant.simulator(0.001).unwrap();
    let mut out = vec![0.0; drive.len() * 2];
    sim.run_block(drive, &mut out).unwrap();
    out
}

#[test]
fn both_interfaces_agree_and_every_play_starts_from_the_initial_state() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    let drive: Vec<f64> = (0..3000).map(|i| 2000.0 * (i as f64 * 0.01).sin()).collect();
    let me = Arc::new(FmuPlant::load(config(&path, None)).unwrap());
    assert_eq!(me.interface(), Interface::ModelExchange);
    assert_eq!(me.version(), "2.0");
    assert_eq!(me.output_units(), ["m", "m"]);
    let cs = Arc::new(FmuPlant::load(config(&path, Some(Interface::CoSimulation))).unwrap());
    let (a, b) = (play(&me, &drive), play(&cs, &drive));
    let scale = a.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    assert!(scale > 1e-3, "the drive moves the car");
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-12 * scale));
    // The first response sample is the rest state; a reset replays the same bits.
    assert_eq!((a[0], a[1]), (0.0, 0.0));
    let mut sim = me.simulator(0.001).unwrap();
    let mut first = vec![0.0; 6000];
    sim.run_block(&drive, &mut first).unwrap();
    sim.reset();
    let mut again = vec![0.0; 6000];
    sim.run_block(&drive[..1000], &mut again[..2000]).unwrap();
    sim.run_block(&drive[1000..], &mut again[2000..]).unwrap();
    assert!(first.iter().zip(&again).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_eq!(first, a);
}

#[test]
fn a_config_the_description_does_not_bear_is_refused_before_loading() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.fmu");
    rigloop_fmu::example::write("quarter-car-ns", &path).unwrap();
    let mut c = config(&path, None);
    c.parameters.clear();
    let cases: Vec<(PlantConfig, Role, &str)> = vec![
        (PlantConfig { inputs: vec!["nope".into()], ..c.clone() }, Role::Input, "no variable 'nope'"),
        (PlantConfig { inputs: vec!["zu".into()], ..c.clone() }, Role::Input, "causality \"output\""),
        (PlantConfig { outputs: vec!["z".into(), "f".into()], ..c.clone() }, Role::Output, "causality \"input\""),
        (PlantConfig { outputs: vec!["z".into(), "z".into()], ..c.clone() }, Role::Output, "named twice"),
        (
            PlantConfig { parameters: [("der(z)".to_string(), 1.0)].into_iter().collect(), ..c.clone() },
            Role::Parameter,
            "causality \"local\"",
        ),
    ];
    for (bad, role, words) in cases {
        let e = FmuPlant::load(bad).unwrap_err();
        let got = match &e {
            FmuError::UnknownVariable { role, .. }
            | FmuError::WrongVariable { role, .. }
            | FmuError::Duplicate { role, .. } => *role,
            other => panic!("{words}: {other}"),
        };
        assert_eq!(got, role, "{e}");
        assert!(e.to_string().contains(words), "{e}");
    }
    // A parameter value the FMU refuses at initialisation fails at load, with its message.
    let mut zero = c.clone();
    zero.parameters.insert("M".into(), 0.0);
    let e = FmuPlant::load(zero).unwrap_err().to_string();
    assert!(e.contains("fmi2ExitInitializationMode") && e.contains("masses M and mu must be positive"), "{e}");
}

#[test]
fn an_injected_error_is_reported_with_the_time_and_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc.fmu");
    rigloop_fmu::example::write("quarter-car", &path).unwrap();
    for interface in [Interface::ModelExchange, Interface::CoSimulation] {
        let mut c = config(&path, Some(interface));
        c.parameters.insert("fail_time".into(), 0.25);
        let plant = Arc::new(FmuPlant::load(c).unwrap());
        let mut sim = plant.simulator(0.001).unwrap();
        let mut out = vec![0.0; 2000];
        match sim.run_block(&[1.0; 1000], &mut out) {
            Err(FmuError::Call { function, time, message, .. }) => {
                assert!(message.contains("injected failure at t = 0.25"), "{message}");
                assert!((time - 0.25).abs() < 1e-9, "{function} at {time}");
            }
            other => panic!("{interface:?}: {other:?}"),
        }
    }
}

/// The FMI 3.0 twin of `quarter-car`: its Model Exchange gives the FMI 2.0 FMU's bits; its
/// Co-Simulation holds the input over a step (FMI 3.0 has no input derivatives), so it differs
/// from the ramped input of Model Exchange by a little; every play of either is the same bits.
#[test]
fn the_fmi3_quarter_car_plays_like_its_fmi2_twin() {
    let dir = tempfile::tempdir().unwrap();
    let (p2, p3) = (dir.path().join("qc2.fmu"), dir.path().join("qc3.fmu"));
    rigloop_fmu::example::write("quarter-car", &p2).unwrap();
    rigloop_fmu::example::write("quarter-car-fmi3", &p3).unwrap();
    let drive: Vec<f64> = (0..3000).map(|i| 2000.0 * (i as f64 * 0.01).sin()).collect();
    let me2 = Arc::new(FmuPlant::load(config(&p2, None)).unwrap());
    let me3 = Arc::new(FmuPlant::load(config(&p3, None)).unwrap());
    assert_eq!(me3.interface(), Interface::ModelExchange);
    assert_eq!(me3.version(), "3.0");
    assert!(me3.description().is_fmi3());
    assert_eq!(me3.output_units(), ["m", "m"]);
    let (a2, a3) = (play(&me2, &drive), play(&me3, &drive));
    assert!(a2.iter().any(|y| y.abs() > 1e-3), "the drive moves the car");
    assert!(a2.iter().zip(&a3).all(|(x, y)| x.to_bits() == y.to_bits()), "FMI 3.0 Model Exchange differs");
    // A reset replays the same bits, in blocks.
    let mut sim = me3.simulator(0.001).unwrap();
    let mut first = vec![0.0; 6000];
    sim.run_block(&drive, &mut first).unwrap();
    sim.reset();
    let mut again = vec![0.0; 6000];
    sim.run_block(&drive[..1234], &mut again[..2468]).unwrap();
    sim.run_block(&drive[1234..], &mut again[2468..]).unwrap();
    assert!(first.iter().zip(&again).all(|(x, y)| x.to_bits() == y.to_bits()));

    let cs3 = Arc::new(FmuPlant::load(config(&p3, Some(Interface::CoSimulation))).unwrap());
    assert_eq!(cs3.interface(), Interface::CoSimulation);
    let b3 = play(&cs3, &drive);
    // The input held over each step instead of ramped: a small difference (a half-step delay
    // of the drive), never none.
    let scale = a2.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    let diff = a3.iter().zip(&b3).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale;
    eprintln!("FMI 3.0 Co-Simulation (input held) vs Model Exchange (input ramped): {diff:e} of the largest response");
    assert!(diff > 0.0 && diff < 0.05, "{diff:e}");
    let mut sim = cs3.simulator(0.001).unwrap();
    let mut again = vec![0.0; 6000];
    sim.run_block(&drive[..999], &mut again[..1998]).unwrap();
    sim.run_block(&drive[999..], &mut again[1998..]).unwrap();
    assert!(b3.iter().zip(&again).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn an_fmi3_injected_error_is_reported_with_the_fmi3_function_and_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("qc3.fmu");
    rigloop_fmu::example::write("quarter-car-fmi3", &path).unwrap();
    for (interface, wanted) in
        [(Interface::ModelExchange, "fmi3GetContinuousStateDerivatives"), (Interface::CoSimulation, "fmi3DoStep")]
    {
        let mut c = config(&path, Some(interface));
        c.parameters.insert("fail_time".into(), 0.25);
        let plant = Arc::new(FmuPlant::load(c).unwrap());
        let mut sim = plant.simulator(0.001).unwrap();
        let mut out = vec![0.0; 2000];
        let e = sim.run_block(&[1.0; 1000], &mut out).unwrap_err();
        let text = e.to_string();
        match e {
            FmuError::Call { function, time, message, .. } => {
                assert_eq!(function, wanted);
                assert!(message.contains("injected failure at t = 0.25"), "{message}");
                assert!((time - 0.25).abs() < 1e-9, "{function} at {time}");
                assert!(text.contains("returned fmi3Error"), "{text}");
            }
            other => panic!("{interface:?}: {other:?}"),
        }
        // The broken instance is replaced at the next reset: the play works again.
        sim.reset();
        let e = sim.run_block(&[1.0; 100], &mut out[..200]);
        assert!(e.is_ok(), "{e:?}");
    }
    // A parameter the FMU refuses at initialisation fails at load, with its message.
    let mut zero = config(&path, None);
    zero.parameters.insert("M".into(), 0.0);
    let e = FmuPlant::load(zero).unwrap_err().to_string();
    assert!(e.contains("fmi3ExitInitializationMode") && e.contains("masses M and mu must be positive"), "{e}");
}
