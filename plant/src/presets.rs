//! Preset models (`docs/thesis-cases.md` and beyond): each is a [`Model`] of the generic form, built from
//! a named parameter set whose defaults are the thesis' linear values.

use crate::elements::{Law, NonSmooth};
use crate::model::{Element, Input, Model, ModelError, Output};
use std::collections::BTreeMap;

/// Names of the preset models.
pub const PRESETS: &[&str] = &["sdof", "quarter-car", "half-car", "full-car", "quarter-car-ns"];

/// Default (linear) parameter set of a preset, in a stable order.
pub fn default_params(preset: &str) -> Option<Vec<(&'static str, f64)>> {
    Some(match preset {
        "sdof" => vec![("m", 100.0), ("k", 20_000.0), ("c", 20.0), ("k_3", 0.0)],
        "quarter-car" => vec![
            ("M", 240.0),
            ("mu", 36.0),
            ("ks", 42_000.0),
            ("cs", 980.0),
            ("ks_3", 0.0),
            ("kt", 320_000.0),
            ("kt_3", 0.0),
        ],
        "half-car" => vec![
            ("Ma", 550.0),
            ("I", 750.0),
            ("l1", 1.1),
            ("l2", 1.4),
            ("m1", 40.0),
            ("m2", 40.0),
            ("k1", 18_400.0),
            ("c1", 3_969.0),
            ("k1_3", 0.0),
            ("k2", 20_000.0),
            ("c2", 3_969.0),
            ("k2_3", 0.0),
            ("k3", 220_000.0),
            ("c3", 31.69),
            ("k3_3", 0.0),
            ("k4", 220_000.0),
            ("c4", 31.69),
            ("k4_3", 0.0),
        ],
        // A four-poster full vehicle: bounce, pitch, roll and four wheels. Body corners sit at
        // (+l1 front / -l2 rear, +-w/2); wheel masses and tyre values follow the half car.
        "full-car" => vec![
            ("M", 1200.0),
            ("Iy", 1800.0),
            ("Ix", 450.0),
            ("l1", 1.2),
            ("l2", 1.5),
            ("wf", 1.5),
            ("wr", 1.5),
            ("mf", 40.0),
            ("mr", 40.0),
            ("ksf", 20_000.0),
            ("csf", 1_500.0),
            ("ksf_3", 0.0),
            ("ksr", 22_000.0),
            ("csr", 1_500.0),
            ("ksr_3", 0.0),
            ("kt", 220_000.0),
            ("ct", 31.69),
            ("kt_3", 0.0),
        ],
        // The thesis quarter car with non-smooth elements (`docs/scenario.md`): an asymmetric
        // suspension damper, a compression bump stop (and optionally a rebound stop), a tyre
        // that lifts off once its static load (M + mu) g is relieved.
        "quarter-car-ns" => vec![
            ("M", 240.0),
            ("mu", 36.0),
            ("ks", 42_000.0),
            ("ks_3", 0.0),
            ("cs_c", 600.0),
            ("cs_r", 1_400.0),
            ("kb", 420_000.0),
            ("gb", 0.015),
            ("kr", 0.0),
            ("gr", 0.05),
            ("kt", 320_000.0),
            ("ct", 0.0),
            ("g", 9.81),
        ],
        _ => return None,
    })
}

/// The parameters of `quarter-car-ns` that must not be negative (`kt` must be positive).
const NS_NON_NEGATIVE: &[&str] = &["cs_c", "cs_r", "kb", "gb", "kr", "gr", "ct", "g"];

/// Builds preset `name` with `overrides` applied to its default parameters.
pub fn build(name: &str, overrides: &BTreeMap<String, f64>) -> Result<Model, ModelError> {
    let defaults = default_params(name).ok_or_else(|| {
        ModelError::new("model.preset", format!("unknown preset '{name}' (known: {})", PRESETS.join(", ")))
    })?;
    let mut p: BTreeMap<&str, f64> = defaults.iter().cloned().collect();
    for (k, v) in overrides {
        match p.get_mut(k.as_str()) {
            Some(slot) => {
                if !v.is_finite() {
                    return Err(ModelError::new(format!("model.params.{k}"), format!("must be finite, not {v}")));
                }
                *slot = *v
            }
            None => {
                let known: Vec<&str> = defaults.iter().map(|(n, _)| *n).collect();
                return Err(ModelError::new(
                    format!("model.params.{k}"),
                    format!("is not a parameter of preset '{name}' (known: {})", known.join(", ")),
                ));
            }
        }
    }
    if name == "quarter-car-ns" {
        for (k, v) in &p {
            let positive = *k == "kt";
            if (NS_NON_NEGATIVE.contains(k) && *v < 0.0) || (positive && *v <= 0.0) {
                let bound = if positive { "positive" } else { "at least 0" };
                return Err(ModelError::new(format!("model.params.{k}"), format!("must be {bound}, not {v}")));
            }
        }
    }
    let g = |k: &str| p[k];
    let el = |name: &str, coupling: Vec<f64>, k: &str, c: Option<&str>| Element {
        name: name.to_string(),
        coupling,
        k: g(k),
        k_cubic: g(&format!("{k}_3")),
        c: c.map(&g).unwrap_or(0.0),
    };
    let out = |name: &str, vector: Vec<f64>, unit: &str| Output { name: name.into(), vector, unit: unit.into() };
    let inp = |name: &str, vector: Vec<f64>| Input { name: name.into(), vector };
    let model = match name {
        "sdof" => Model {
            dofs: vec!["y".into()],
            mass: vec![g("m")],
            elements: vec![el("k", vec![1.0], "k", Some("c"))],
            inputs: vec![inp("f", vec![1.0])],
            outputs: vec![out("y", vec![1.0], "m")],
            nonsmooth: Vec::new(),
            fmu: None,
        },
        "quarter-car" => Model {
            dofs: vec!["z".into(), "zu".into()],
            mass: vec![g("M"), g("mu")],
            elements: vec![el("ks", vec![1.0, -1.0], "ks", Some("cs")), el("kt", vec![0.0, 1.0], "kt", None)],
            inputs: vec![inp("f", vec![0.0, -1.0])],
            outputs: vec![out("z", vec![1.0, 0.0], "m"), out("zu", vec![0.0, 1.0], "m")],
            nonsmooth: Vec::new(),
            fmu: None,
        },
        "quarter-car-ns" => {
            let ns = |name: &str, coupling: Vec<f64>, law: Law| NonSmooth { name: name.into(), coupling, law };
            let mut nonsmooth = vec![
                ns("cs", vec![1.0, -1.0], Law::Damper { c_compression: g("cs_c"), c_rebound: g("cs_r") }),
                ns(
                    "bump",
                    vec![1.0, -1.0],
                    Law::BumpStop { k: g("kb"), gap_compression: Some(g("gb")), gap_rebound: None },
                ),
            ];
            if g("kr") > 0.0 {
                nonsmooth.push(ns(
                    "rebound",
                    vec![1.0, -1.0],
                    Law::BumpStop { k: g("kr"), gap_compression: None, gap_rebound: Some(g("gr")) },
                ));
            }
            let preload = (g("M") + g("mu")) * g("g");
            nonsmooth.push(ns("kt", vec![0.0, 1.0], Law::Contact { k: g("kt"), c: g("ct"), preload }));
            Model {
                dofs: vec!["z".into(), "zu".into()],
                mass: vec![g("M"), g("mu")],
                elements: vec![el("ks", vec![1.0, -1.0], "ks", None)],
                inputs: vec![inp("f", vec![0.0, -1.0])],
                outputs: vec![out("z", vec![1.0, 0.0], "m"), out("zu", vec![0.0, 1.0], "m")],
                nonsmooth,
                fmu: None,
            }
        }
        "half-car" => {
            let (l1, l2) = (g("l1"), g("l2"));
            Model {
                dofs: vec!["z1".into(), "z2".into(), "z3".into(), "z4".into()],
                mass: vec![g("Ma"), g("I"), g("m1"), g("m2")],
                elements: vec![
                    el("k1", vec![1.0, -l1, -1.0, 0.0], "k1", Some("c1")),
                    el("k2", vec![1.0, l2, 0.0, -1.0], "k2", Some("c2")),
                    el("k3", vec![0.0, 0.0, 1.0, 0.0], "k3", Some("c3")),
                    el("k4", vec![0.0, 0.0, 0.0, 1.0], "k4", Some("c4")),
                ],
                inputs: vec![inp("fa", vec![0.0, 0.0, -1.0, 0.0]), inp("fb", vec![0.0, 0.0, 0.0, -1.0])],
                outputs: vec![
                    out("z1", vec![1.0, 0.0, 0.0, 0.0], "m"),
                    out("z2", vec![0.0, 1.0, 0.0, 0.0], "rad"),
                    out("z3", vec![0.0, 0.0, 1.0, 0.0], "m"),
                    out("z4", vec![0.0, 0.0, 0.0, 1.0], "m"),
                ],
                nonsmooth: Vec::new(),
                fmu: None,
            }
        }
        "full-car" => {
            let (l1, l2, hf, hr) = (g("l1"), g("l2"), g("wf") / 2.0, g("wr") / 2.0);
            // q = [z, theta (pitch, nose down positive like the half car), phi (roll), w_fl, w_fr, w_rl, w_rr]
            let corner = |x: f64, y: f64| vec![1.0, x, y];
            let corners =
                [("fl", corner(-l1, hf)), ("fr", corner(-l1, -hf)), ("rl", corner(l2, hr)), ("rr", corner(l2, -hr))];
            let mut elements = Vec::new();
            let mut inputs = Vec::new();
            let mut outputs = Vec::new();
            for (w, (name, c)) in corners.iter().enumerate() {
                let front = w < 2;
                let mut a = vec![0.0; 7];
                a[..3].copy_from_slice(c);
                a[3 + w] = -1.0;
                let (k, cd) = if front { ("ksf", "csf") } else { ("ksr", "csr") };
                elements.push(el(&format!("susp_{name}"), a, k, Some(cd)));
                let mut t = vec![0.0; 7];
                t[3 + w] = 1.0;
                elements.push(el(&format!("tyre_{name}"), t.clone(), "kt", Some("ct")));
                inputs.push(inp(&format!("f_{name}"), t.iter().map(|x| -x).collect()));
                let mut s = vec![0.0; 7];
                s[..3].copy_from_slice(c);
                outputs.push(out(&format!("body_{name}"), s, "m"));
            }
            for (w, (name, _)) in corners.iter().enumerate() {
                let mut s = vec![0.0; 7];
                s[3 + w] = 1.0;
                outputs.push(out(&format!("wheel_{name}"), s, "m"));
            }
            Model {
                dofs: ["z", "pitch", "roll", "w_fl", "w_fr", "w_rl", "w_rr"].iter().map(|s| s.to_string()).collect(),
                mass: vec![g("M"), g("Iy"), g("Ix"), g("mf"), g("mf"), g("mr"), g("mr")],
                elements,
                inputs,
                outputs,
                nonsmooth: Vec::new(),
                fmu: None,
            }
        }
        _ => unreachable!("default_params covers every preset"),
    };
    Ok(model)
}
