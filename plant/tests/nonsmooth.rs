//! The non-smooth elements (`plant/src/elements.rs`) against hand-computed forces, energy checks
//! of the non-smooth kernel, a non-smooth element of no effect against the smooth model, the
//! validation of `[[model.nonsmooth]]`, and the per-sample path's allocations.

use rigloop_plant::elements::{Law, NonSmooth};
use rigloop_plant::presets;
use rigloop_plant::{Model, Simulator};
use rigloop_scenario::scenario::Scenario;
use std::cell::Cell;
use std::collections::BTreeMap;

// A counting allocator (per thread, so that tests running alongside do not count).
struct Counting;
thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn the_asymmetric_damper_takes_its_compression_and_rebound_coefficients() {
    let law = Law::Damper { c_compression: 600.0, c_rebound: 1400.0 };
    // compression (d' < 0): 600 * -0.5; rebound (d' > 0): 1400 * 0.5; the deflection plays no part
    assert_eq!(law.force(0.0, -0.5, 0.0), -300.0);
    assert_eq!(law.force(0.3, -0.5, 0.0), -300.0);
    assert_eq!(law.force(0.0, 0.5, 0.0), 700.0);
    assert_eq!(law.force(-0.1, 0.25, 0.0), 350.0);
    assert_eq!(law.force(0.0, 0.0, 0.0), 0.0);
    assert_eq!(law.stiffest(), (0.0, 1400.0));
}

#[test]
fn the_damper_table_interpolates_and_extrapolates_linearly() {
    let law = Law::DamperTable { velocity: vec![-1.0, 0.0, 1.0, 2.0], force: vec![-800.0, 0.0, 2000.0, 2500.0] };
    for (v, f) in [
        (-1.0, -800.0),
        (0.0, 0.0),
        (1.0, 2000.0),
        (2.0, 2500.0),
        (0.5, 1000.0),
        (-0.25, -200.0),
        (1.5, 2250.0),
        // beyond the ends: along the first segment (slope 800) and the last one (slope 500)
        (-2.0, -1600.0),
        (-3.5, -2800.0),
        (3.0, 3000.0),
        (10.0, 6500.0),
    ] {
        assert!(close(law.force(0.0, v, 0.0), f), "v = {v}: {} != {f}", law.force(0.0, v, 0.0));
    }
    assert_eq!(law.stiffest(), (0.0, 2000.0));
}

#[test]
fn a_bump_stop_acts_only_beyond_its_gaps_and_never_pulls() {
    let law = Law::BumpStop { k: 1.0e5, gap_compression: Some(0.02), gap_rebound: Some(0.05) };
    // inside the gap on both sides: nothing
    for d in [-0.02, -0.019, -0.01, 0.0, 0.01, 0.049, 0.05] {
        assert_eq!(law.force(d, 3.0, 0.0), 0.0, "d = {d}");
    }
    // beyond: k times the excess, pushing back (f < 0 in compression, > 0 in rebound)
    assert!(close(law.force(-0.03, 0.0, 0.0), -1000.0));
    assert!(close(law.force(-0.12, -1.0, 0.0), -10_000.0));
    assert!(close(law.force(0.06, 0.0, 0.0), 1000.0));
    assert!(close(law.force(0.25, 1.0, 0.0), 20_000.0));
    // one side only: the other has no stop however far it goes
    let compression_only = Law::BumpStop { k: 1.0e5, gap_compression: Some(0.02), gap_rebound: None };
    assert_eq!(compression_only.force(5.0, 0.0, 0.0), 0.0);
    assert!(close(compression_only.force(-0.03, 0.0, 0.0), -1000.0));
    let rebound_only = Law::BumpStop { k: 1.0e5, gap_compression: None, gap_rebound: Some(0.0) };
    assert_eq!(rebound_only.force(-5.0, 0.0, 0.0), 0.0);
    assert!(close(rebound_only.force(0.01, 0.0, 0.0), 1000.0));
    // Over a sweep of deflections and rates: the force always points back towards the gap
    // (f d >= 0, a restoring force, never one pulling further in), zero inside, and is at most
    // k times the excess.
    for i in -2000..=2000 {
        let d = i as f64 * 1.0e-4;
        for dv in [-2.0, 0.0, 2.0] {
            let f = law.force(d, dv, 0.0);
            assert!(f * d >= 0.0, "d = {d}: f = {f} pulls");
            let excess = if d < 0.0 { (-d - 0.02).max(0.0) } else { (d - 0.05).max(0.0) };
            assert!(f.abs() <= 1.0e5 * excess * (1.0 + 1e-12), "d = {d}: f = {f}");
            if excess == 0.0 {
                assert_eq!(f, 0.0, "d = {d}");
            }
        }
    }
}

#[test]
fn the_tyre_contact_is_zero_in_lift_off_and_never_negative() {
    let (k, c, preload) = (320_000.0, 1000.0, 2708.0);
    let law = Law::Contact { k, c, preload };
    let contact = |d: f64, dv: f64| law.contact_force(d, dv).unwrap();
    // at rest the tyre carries its static load
    assert!(close(contact(0.0, 0.0), 2708.0));
    // compressed further: preload + k |d| (+ c |d'| while compressing)
    assert!(close(contact(-0.01, 0.0), 2708.0 + 3200.0));
    assert!(close(contact(-0.01, -0.5), 2708.0 + 3200.0 + 500.0));
    // relieved but in contact: preload - k d
    assert!(close(contact(0.005, 0.0), 2708.0 - 1600.0));
    // the wheel has left the road (k d >= preload, d >= 8.4625 mm): zero, whatever the rate
    for dv in [-5.0, -0.1, 0.0, 0.1, 5.0] {
        assert_eq!(contact(0.0085, dv), 0.0);
        assert_eq!(contact(0.1, dv), 0.0);
    }
    // in contact but unloading fast: the damper would pull, the contact force is clamped at 0
    assert_eq!(contact(0.008, 1.0), 0.0); // 2708 - 2560 - 1000 < 0
    assert!(close(contact(0.008, 0.1), 2708.0 - 2560.0 - 100.0));
    // the element force is the change from the static load: k d + c d' in contact
    assert!(close(law.force(-0.01, -0.5, 0.0), -3200.0 - 500.0));
    assert_eq!(law.force(0.1, 0.0, 0.0), preload);
    // never negative over a sweep of deflections and rates
    for i in -300..=300 {
        let d = i as f64 * 1.0e-4;
        for j in -50..=50 {
            let dv = j as f64 * 0.1;
            let p = contact(d, dv);
            assert!(p >= 0.0, "d = {d}, d' = {dv}: contact force {p} pulls");
            if k * d >= preload {
                assert_eq!(p, 0.0, "d = {d}: lifted off but carries {p}");
            }
        }
    }
}

#[test]
fn the_bouc_wen_force_and_state_rate_follow_the_equations() {
    let law = Law::BoucWen { k: 1.0e4, alpha: 0.3, a: 1.0, beta: 50.0, gamma: 50.0, n: 1.0 };
    // F = alpha k d + (1 - alpha) k z
    assert!(close(law.force(0.01, 0.0, 0.004), 0.3 * 1.0e4 * 0.01 + 0.7 * 1.0e4 * 0.004));
    // z' = A d' - beta |d'| |z|^(n-1) z - gamma d' |z|^n
    assert!(close(law.z_rate(0.1, 0.005), 0.1 - 50.0 * 0.1 * 0.005 - 50.0 * 0.1 * 0.005));
    assert!(close(law.z_rate(-0.1, 0.005), -0.1 - 50.0 * 0.1 * 0.005 + 50.0 * 0.1 * 0.005));
    assert!(close(law.z_rate(0.1, 0.0), 0.1));
    // at the ultimate z_u = (A / (beta + gamma))^(1/n) = 0.01, loading further does not grow it
    assert!(law.z_rate(0.1, 0.01).abs() < 1e-15);
    let n2 = Law::BoucWen { k: 1.0e4, alpha: 0.3, a: 2.0, beta: 40.0, gamma: 10.0, n: 2.0 };
    let (dv, z) = (0.1_f64, -0.005_f64);
    let expected = 2.0 * dv - 40.0 * dv.abs() * z.abs() * z - 10.0 * dv * z * z;
    assert!(close(n2.z_rate(dv, z), expected));
}

/// Integrates z of `law` with RK4 over `periods` cycles of `d = x0 sin(w t)` and returns the
/// loop area `integral F dd` over the last cycle and the largest |z|.
fn bouc_wen_loop(law: &Law, x0: f64, w: f64, periods: usize) -> (f64, f64) {
    let steps = 4000;
    let h = 2.0 * std::f64::consts::PI / w / steps as f64;
    let d = |t: f64| x0 * (w * t).sin();
    let dv = |t: f64| x0 * w * (w * t).cos();
    let (mut z, mut zmax, mut area) = (0.0_f64, 0.0_f64, 0.0);
    for s in 0..periods * steps {
        let t = s as f64 * h;
        let k1 = law.z_rate(dv(t), z);
        let k2 = law.z_rate(dv(t + 0.5 * h), z + 0.5 * h * k1);
        let k3 = law.z_rate(dv(t + 0.5 * h), z + 0.5 * h * k2);
        let k4 = law.z_rate(dv(t + h), z + h * k3);
        let z1 = z + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if s >= (periods - 1) * steps {
            // trapezoid of F dd over the step
            let (f0, f1) = (law.force(d(t), 0.0, z), law.force(d(t + h), 0.0, z1));
            area += 0.5 * (f0 + f1) * (d(t + h) - d(t));
        }
        z = z1;
        zmax = zmax.max(z.abs());
    }
    (area, zmax)
}

#[test]
fn bouc_wen_dissipates_over_a_closed_cycle_and_its_z_stays_bounded() {
    for (beta, gamma, n) in [(50.0, 50.0, 1.0), (80.0, 20.0, 1.0), (60.0, -30.0, 1.0), (3000.0, 1000.0, 2.0)] {
        let law = Law::BoucWen { k: 1.0e4, alpha: 0.2, a: 1.0, beta, gamma, n };
        let z_u = (1.0_f64 / (beta + gamma)).powf(1.0 / n);
        for x0 in [0.2 * z_u, z_u, 5.0 * z_u] {
            let (area, zmax) = bouc_wen_loop(&law, x0, 2.0 * std::f64::consts::PI, 3);
            assert!(area > 0.0, "beta {beta} gamma {gamma} n {n} x0 {x0}: loop area {area} does not dissipate");
            // |z| never exceeds max(z_u, the amplitude itself) (A = 1: z grows no faster than d)
            assert!(zmax <= z_u.max(x0) * (1.0 + 1e-6), "z reached {zmax}, z_u = {z_u}");
        }
        // The purely elastic share (alpha = 1) closes the loop on itself: no area.
        let elastic = Law::BoucWen { k: 1.0e4, alpha: 1.0, a: 1.0, beta, gamma, n };
        assert!(bouc_wen_loop(&elastic, z_u, 2.0 * std::f64::consts::PI, 2).0.abs() < 1e-9);
    }
}

/// A single mass on `laws` (each coupled straight to the ground).
fn one_mass(m: f64, laws: Vec<Law>) -> Model {
    let model = Model {
        dofs: vec!["x".into()],
        mass: vec![m],
        elements: vec![],
        inputs: vec![rigloop_plant::model::Input { name: "f".into(), vector: vec![1.0] }],
        outputs: vec![rigloop_plant::model::Output { name: "x".into(), vector: vec![1.0], unit: "m".into() }],
        nonsmooth: laws
            .into_iter()
            .enumerate()
            .map(|(i, law)| NonSmooth { name: format!("e{i}"), coupling: vec![1.0], law })
            .collect(),
        fmu: None,
    };
    model.validate().unwrap();
    model
}

#[test]
fn a_mass_between_bump_stops_conserves_its_energy() {
    // The mass flies freely across the gap and bounces off either stop: kinetic plus the stop's
    // potential energy stays what it was, to RK4's accuracy, over many bounces.
    let (m, k, gc, gr) = (10.0, 4.0e5, 0.01, 0.02);
    let law = Law::BumpStop { k, gap_compression: Some(gc), gap_rebound: Some(gr) };
    let model = one_mass(m, vec![law]);
    let dt = 1.0e-4;
    let mut sim = Simulator::new(&model, dt);
    assert_eq!(sim.kernel(), "nonsmooth");
    sim.set_state(&[0.0], &[1.0]);
    let energy = |x: f64, v: f64| {
        let excess = if x < -gc {
            -gc - x
        } else if x > gr {
            x - gr
        } else {
            0.0
        };
        0.5 * m * v * v + 0.5 * k * excess * excess
    };
    let e0 = energy(0.0, 1.0);
    let (mut bounces, mut last_sign, mut worst) = (0, 1.0, 0.0_f64);
    let mut y = [0.0];
    for _ in 0..200_000 {
        sim.run_block(&[0.0], &mut y).unwrap();
        let (x, v) = (sim.positions()[0], sim.velocities()[0]);
        worst = worst.max((energy(x, v) - e0).abs() / e0);
        if v.signum() != last_sign {
            bounces += 1;
            last_sign = v.signum();
        }
    }
    assert!(bounces > 50, "only {bounces} bounces");
    assert!(worst < 1e-4, "energy drifted by {worst} of its value");
}

#[test]
fn a_bouc_wen_mass_loses_energy_and_its_z_stays_bounded() {
    // The same mass on a purely hysteretic element (alpha = 0.2): its free oscillation decays.
    let law = Law::BoucWen { k: 4.0e5, alpha: 0.2, a: 1.0, beta: 50.0, gamma: 50.0, n: 1.0 };
    let model = one_mass(10.0, vec![law.clone()]);
    let mut sim = Simulator::new(&model, 1.0e-4);
    sim.set_state(&[0.0], &[1.0]);
    let mut y = [0.0];
    let (mut zmax, mut peak_late) = (0.0_f64, 0.0_f64);
    for s in 0..40_000 {
        sim.run_block(&[0.0], &mut y).unwrap();
        let z = sim.hysteretic_states()[0];
        zmax = zmax.max(z.abs());
        if s > 30_000 {
            peak_late = peak_late.max(sim.velocities()[0].abs());
        }
    }
    assert_eq!(sim.hysteretic_states().len(), 1);
    assert!(zmax <= 0.01 * (1.0 + 1e-6), "z reached {zmax}, z_u = 0.01");
    assert!(peak_late < 0.8, "the velocity amplitude is still {peak_late} of 1");
    // the reset clears z with the state
    sim.reset();
    assert_eq!(sim.hysteretic_states(), &[0.0]);
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// A broadband drive of `samples` samples on one input.
fn drive(samples: usize, scale: f64) -> Vec<f64> {
    (0..samples)
        .map(|i| scale * ((i as f64 * 0.013).sin() + 0.6 * (i as f64 * 0.071).sin() * ((i % 5) as f64 - 2.0)))
        .collect()
}

/// Runs `sim` from rest over `drive` in blocks of `block`; the response, then the state.
fn run(sim: &mut Simulator, drive: &[f64], block: usize) -> Vec<f64> {
    let (n_in, n_out) = (sim.n_inputs(), sim.n_outputs());
    let mut out = vec![0.0; drive.len() / n_in * n_out];
    sim.reset();
    for (d, y) in drive.chunks(block * n_in).zip(out.chunks_mut(block * n_out)) {
        sim.run_block(d, y).unwrap();
    }
    out.extend_from_slice(sim.positions());
    out.extend_from_slice(sim.velocities());
    out
}

#[test]
fn a_non_smooth_element_of_no_effect_gives_the_smooth_models_bits() {
    let smooth = presets::build("quarter-car", &BTreeMap::new()).unwrap();
    let d = drive(4000, 3000.0);
    let reference = run(&mut Simulator::new(&smooth, 0.001), &d, 4000);
    let travel = reference.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    assert!(travel > 1e-3, "nothing moved");
    // A bump stop whose gaps are wider than any motion, on the suspension.
    let mut with_stop = smooth.clone();
    with_stop.nonsmooth.push(NonSmooth {
        name: "bump".into(),
        coupling: vec![1.0, -1.0],
        law: Law::BumpStop { k: 1.0e6, gap_compression: Some(1.0), gap_rebound: Some(1.0) },
    });
    with_stop.validate().unwrap();
    let mut sim = Simulator::new(&with_stop, 0.001);
    assert_eq!(sim.kernel(), "nonsmooth");
    assert!(same_bits(&run(&mut sim, &d, 4000), &reference), "an idle bump stop changed the bits");
    assert!(same_bits(&run(&mut sim, &d, 37), &reference), "a block split changed the bits");

    // The non-smooth quarter car with symmetric damping, a stop it never reaches and a tyre
    // preload it never relieves is the thesis quarter car (the damper force is added apart from
    // the spring's, so to rounding).
    let params: BTreeMap<String, f64> = [("cs_c", 980.0), ("cs_r", 980.0), ("gb", 1.0), ("g", 1.0e4)]
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    let ns = presets::build("quarter-car-ns", &params).unwrap();
    let out = run(&mut Simulator::new(&ns, 0.001), &d, 250);
    let scale = reference.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
    let worst = out.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale.max(1.0), "{worst} against {scale}");
}

#[test]
fn the_non_smooth_quarter_car_engages_its_stop_and_lifts_off() {
    let model = presets::build("quarter-car-ns", &BTreeMap::new()).unwrap();
    assert_eq!(model.nonsmooth.len(), 3);
    let mut sim = Simulator::new(&model, 0.001);
    assert_eq!(sim.kernel(), "nonsmooth");
    // A slow force on the wheel, up and down (b = [0, -1]: f < 0 pushes the wheel up): it
    // closes the bump stop's gap one way and lifts the tyre off the other.
    let d: Vec<f64> = (0..6000).map(|i| -12_000.0 * (i as f64 * 0.002).sin()).collect();
    let out = run(&mut sim, &d, 6000);
    let gb = presets::default_params("quarter-car-ns").unwrap().iter().find(|(n, _)| *n == "gb").unwrap().1;
    let compression = (0..6000).map(|i| out[2 * i] - out[2 * i + 1]).fold(0.0_f64, f64::min);
    assert!(compression < -gb, "the stop was not reached: deflection {compression}");
    let preload_travel = (240.0 + 36.0) * 9.81 / 320_000.0;
    let lift = (0..6000).map(|i| out[2 * i + 1]).fold(0.0_f64, f64::max);
    assert!(lift > preload_travel, "the tyre never lifted off: zu peaked at {lift}");
    // the stop holds the suspension back: without it, it compresses further
    let free = presets::build("quarter-car-ns", &BTreeMap::from([("kb".to_string(), 0.0)])).unwrap();
    let out_free = run(&mut Simulator::new(&free, 0.001), &d, 6000);
    let free_compression = (0..6000).map(|i| out_free[2 * i] - out_free[2 * i + 1]).fold(0.0_f64, f64::min);
    assert!(free_compression < compression - 0.005, "{free_compression} against {compression} with the stop");
    // and the same in blocks
    assert!(same_bits(&run(&mut sim, &d, 37), &out));
}

#[test]
fn the_per_sample_path_does_not_allocate() {
    let mut model = presets::build("quarter-car-ns", &BTreeMap::new()).unwrap();
    model.nonsmooth.push(NonSmooth {
        name: "bw".into(),
        coupling: vec![1.0, -1.0],
        law: Law::BoucWen { k: 1.0e4, alpha: 0.5, a: 1.0, beta: 50.0, gamma: 50.0, n: 1.5 },
    });
    model.nonsmooth.push(NonSmooth {
        name: "table".into(),
        coupling: vec![1.0, -1.0],
        law: Law::DamperTable { velocity: vec![-1.0, 0.0, 1.0], force: vec![-300.0, 0.0, 700.0] },
    });
    model.validate().unwrap();
    let mut sim = Simulator::new(&model, 0.001);
    let d = drive(5000, 5000.0);
    let mut y = vec![0.0; 2 * 5000];
    let before = ALLOCATIONS.with(|a| a.get());
    for (u, out) in d.chunks(250).zip(y.chunks_mut(500)) {
        sim.run_block(u, out).unwrap();
    }
    assert_eq!(ALLOCATIONS.with(|a| a.get()), before, "run_block allocated");
    assert!(y.iter().any(|x| *x != 0.0));
}

/// `Model::from_spec` of a quarter car with the given `[[model.nonsmooth]]` text: the error's
/// text when it fails.
fn spec_error(nonsmooth: &str) -> Option<String> {
    let text = format!("[model]\npreset = \"quarter-car\"\n{nonsmooth}\n");
    match Scenario::from_toml_str(&text, "t.toml", &[]) {
        Err(e) => Some(e.to_string()),
        Ok(s) => Model::from_spec(&s.model).err().map(|e| e.to_string()),
    }
}

#[test]
fn bad_non_smooth_values_are_refused_naming_the_key() {
    let stop = "[[model.nonsmooth]]\nname = \"bump\"\nkind = \"bump-stop\"\nbetween = [\"z\", \"zu\"]\n";
    assert_eq!(spec_error(&format!("{stop}k = 1.0e5\ngap_compression = 0.02")), None);
    for (extra, key) in [
        ("k = -1.0e5\ngap_compression = 0.02", "model.nonsmooth[0].k"),
        ("k = nan\ngap_compression = 0.02", "model.nonsmooth[0].k"),
        ("k = 1.0e5\ngap_compression = -0.02", "model.nonsmooth[0].gap_compression"),
        ("k = 1.0e5\ngap_rebound = nan", "model.nonsmooth[0].gap_rebound"),
        ("k = 1.0e5", "model.nonsmooth[0].gap_compression"),
        ("gap_compression = 0.02", "model.nonsmooth[0].k"),
        ("k = 1.0e5\ngap_compression = 0.02\nc = 3.0", "model.nonsmooth[0].c"),
        ("k = 1.0e5\ngap_compression = 0.02\nstiffness = 3.0", "stiffness"),
    ] {
        let e = spec_error(&format!("{stop}{extra}")).unwrap_or_else(|| panic!("{extra}: accepted"));
        assert!(e.contains(key), "{extra}: {e}");
    }
    let other = |kind: &str, between: &str, rest: &str| {
        format!("[[model.nonsmooth]]\nname = \"e\"\nkind = \"{kind}\"\nbetween = {between}\n{rest}")
    };
    for (text, key) in [
        (other("damper", "[\"z\", \"wheel\"]", "c_compression = 1.0\nc_rebound = 2.0"), "model.nonsmooth[0].between"),
        (other("damper", "[]", "c_compression = 1.0\nc_rebound = 2.0"), "model.nonsmooth[0].between"),
        (other("damper", "[\"z\", \"z\"]", "c_compression = 1.0\nc_rebound = 2.0"), "model.nonsmooth[0].between"),
        (
            other("damper", "[\"z\", \"zu\"]", "c_compression = -1.0\nc_rebound = 2.0"),
            "model.nonsmooth[0].c_compression",
        ),
        (other("damper", "[\"z\", \"zu\"]", "c_compression = 1.0"), "model.nonsmooth[0].c_rebound"),
        (
            other("damper", "[\"z\", \"zu\"]", "table = [[0.0, 0.0], [1.0, 5.0], [1.0, 6.0]]"),
            "model.nonsmooth[0].table",
        ),
        (other("damper", "[\"z\", \"zu\"]", "table = [[0.0, 0.0], [-1.0, 5.0]]"), "model.nonsmooth[0].table"),
        (other("damper", "[\"z\", \"zu\"]", "table = [[0.0, 0.0]]"), "model.nonsmooth[0].table"),
        (other("damper", "[\"z\", \"zu\"]", "table = [[0.0, 0.0], [1.0, nan]]"), "model.nonsmooth[0].table"),
        (other("contact", "[\"zu\"]", "k = 0.0"), "model.nonsmooth[0].k"),
        (other("contact", "[\"zu\"]", "k = 1.0e5\npreload = -5.0"), "model.nonsmooth[0].preload"),
        (other("contact", "[\"zu\"]", "k = 1.0e5\nc = inf"), "model.nonsmooth[0].c"),
        (other("bouc-wen", "[\"zu\"]", "k = 1.0e5\nalpha = 1.5"), "model.nonsmooth[0].alpha"),
        (other("bouc-wen", "[\"zu\"]", "k = 1.0e5\ngamma = 80.0"), "model.nonsmooth[0].gamma"),
        (other("bouc-wen", "[\"zu\"]", "k = 1.0e5\nn = 0.5"), "model.nonsmooth[0].n"),
        (other("bouc-wen", "[\"zu\"]", "k = 1.0e5\nbeta = 0.0"), "model.nonsmooth[0].beta"),
        (other("bouc-wen", "[\"zu\"]", "k = 1.0e5\npreload = 1.0"), "model.nonsmooth[0].preload"),
        (other("slider", "[\"zu\"]", "k = 1.0e5"), "kind"),
    ] {
        let e = spec_error(&text).unwrap_or_else(|| panic!("{text}: accepted"));
        assert!(e.contains(key), "{text}: {e}");
    }
    // the coupling vector in place of `between`, and never both
    let coupling = "[[model.nonsmooth]]\nname = \"e\"\nkind = \"contact\"\nk = 1.0e5\n";
    assert_eq!(spec_error(&format!("{coupling}coupling = [0.0, 1.0]")), None);
    let e = spec_error(&format!("{coupling}coupling = [0.0, 1.0, 2.0]")).unwrap();
    assert!(e.contains("model.nonsmooth[0].coupling"), "{e}");
    let e = spec_error(&format!("{coupling}coupling = [0.0, 1.0]\nbetween = [\"zu\"]")).unwrap();
    assert!(e.contains("model.nonsmooth[0].coupling"), "{e}");
    // a preset's own parameters
    for (k, v) in [("kb", -1.0), ("gb", -0.01), ("kt", 0.0), ("cs_r", -3.0)] {
        let e = presets::build("quarter-car-ns", &BTreeMap::from([(k.to_string(), v)])).unwrap_err().to_string();
        assert!(e.contains(&format!("model.params.{k}")), "{e}");
    }
}

#[test]
fn the_step_check_sees_the_stiffest_state() {
    // The bump stop counts at its stiffness: without it the wheel of a stiff enough stop would
    // pass a step that it cannot integrate once the stop is engaged.
    let stiff = BTreeMap::from([("kb".to_string(), 5.0e7)]);
    let model = presets::build("quarter-car-ns", &stiff).unwrap();
    assert!(rigloop_stability::check_step(&model, 0.001).is_ok());
    assert!(rigloop_stability::check_step(&model, 0.005).is_err());
    let soft = presets::build("quarter-car-ns", &BTreeMap::from([("kb".to_string(), 0.0)])).unwrap();
    assert!(rigloop_stability::check_step(&soft, 0.005).is_ok());
}
