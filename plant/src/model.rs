//! The generic lumped-parameter model (`docs/method.md`, plant models): coordinates with diagonal masses,
//! spring-damper elements along coupling vectors, force inputs and displacement outputs.

/// A model that does not make sense: one sentence naming the scenario key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ModelError {
    /// The dotted scenario key at fault.
    pub key: String,
    /// What is wrong with it.
    pub message: String,
}

impl ModelError {
    /// An error naming `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        ModelError { key: key.into(), message: message.into() }
    }
}

use crate::elements::{Law, NonSmooth};

/// A spring-damper element: deflection `a . q`, force `k d + k_cubic d^3 + c (a . qdot)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Name (the preset parameter prefix).
    pub name: String,
    /// Coupling vector `a_e`.
    pub coupling: Vec<f64>,
    /// Linear stiffness.
    pub k: f64,
    /// Cubic stiffness coefficient.
    pub k_cubic: f64,
    /// Viscous damping.
    pub c: f64,
}

/// A force input `b_j u_j`.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Name.
    pub name: String,
    /// Input vector `b_j`.
    pub vector: Vec<f64>,
}

/// A displacement output `y_i = s_i . q`.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    /// Channel name.
    pub name: String,
    /// Selection vector `s_i`.
    pub vector: Vec<f64>,
    /// Physical unit.
    pub unit: String,
}

/// Largest input or output count the per-line algebra is built for.
pub const MAX_CHANNELS: usize = 16;

/// A validated lumped-parameter model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Names of the generalised coordinates.
    pub dofs: Vec<String>,
    /// Diagonal mass / inertia per coordinate.
    pub mass: Vec<f64>,
    /// Spring-damper elements.
    pub elements: Vec<Element>,
    /// Force inputs.
    pub inputs: Vec<Input>,
    /// Measured outputs.
    pub outputs: Vec<Output>,
    /// Non-smooth elements (`elements.rs`); a model with any runs on the non-smooth kernel.
    pub nonsmooth: Vec<NonSmooth>,
    /// An FMU plant (`[model] fmu = ...`): validated and loaded, run by the FMU engine in
    /// place of the lumped model. Such a model has no coordinates, masses or elements; its
    /// inputs and outputs carry the FMU variables' names (and empty vectors).
    pub fmu: Option<std::sync::Arc<rigloop_fmu::FmuPlant>>,
}

/// The check that a vector has one finite entry per coordinate, naming its key.
type FiniteVec<'a> = dyn Fn(String, &[f64]) -> Result<(), ModelError> + 'a;

/// Most Bouc-Wen elements (internal states) a model may hold.
pub const MAX_HYSTERETIC: usize = 8;

/// The longest channel name or unit, in bytes: an RPC-III header value holds 96 bytes with its
/// terminating NUL.
pub const MAX_LABEL_BYTES: usize = 95;

impl Model {
    /// Number of generalised coordinates.
    pub fn n_dofs(&self) -> usize {
        self.dofs.len()
    }

    /// Number of force inputs.
    pub fn n_inputs(&self) -> usize {
        self.inputs.len()
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// True when some element has a cubic term or the model has non-smooth elements.
    pub fn is_nonlinear(&self) -> bool {
        self.elements.iter().any(|e| e.k_cubic != 0.0) || self.is_nonsmooth()
    }

    /// True when the model has non-smooth elements.
    pub fn is_nonsmooth(&self) -> bool {
        !self.nonsmooth.is_empty()
    }

    /// Checks shapes and values, naming the scenario key of the first problem.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.fmu.is_some() {
            // An FMU plant was validated against its description when it was loaded.
            return Ok(());
        }
        let n = self.dofs.len();
        if n == 0 || n > 64 {
            return Err(ModelError::new("model.dofs", format!("must name between 1 and 64 coordinates, not {n}")));
        }
        if self.mass.len() != n {
            return Err(ModelError::new("model.mass", format!("has {} entries for {n} dofs", self.mass.len())));
        }
        if let Some((i, m)) = self.mass.iter().enumerate().find(|(_, m)| !(m.is_finite() && **m > 0.0)) {
            return Err(ModelError::new(format!("model.mass[{i}]"), format!("must be a positive number, not {m}")));
        }
        let finite_vec = |key: String, v: &[f64]| -> Result<(), ModelError> {
            if v.len() != n {
                return Err(ModelError::new(key, format!("has {} entries for {n} dofs", v.len())));
            }
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(ModelError::new(key, format!("holds a non-finite value {x}")));
            }
            Ok(())
        };
        for (i, e) in self.elements.iter().enumerate() {
            finite_vec(format!("model.element[{i}].coupling"), &e.coupling)?;
            for (what, x) in [("k", e.k), ("k_cubic", e.k_cubic), ("c", e.c)] {
                if !x.is_finite() {
                    return Err(ModelError::new(
                        format!("model.element[{i}].{what}"),
                        format!("must be finite, not {x}"),
                    ));
                }
            }
            if e.c < 0.0 {
                return Err(ModelError::new(
                    format!("model.element[{i}].c"),
                    format!("must not be negative, not {}", e.c),
                ));
            }
        }
        self.validate_nonsmooth(&finite_vec)?;
        // Between 1 and MAX_CHANNELS input or output vectors, every one finite.
        let channels = |what: &str, vectors: Vec<&[f64]>| -> Result<(), ModelError> {
            if vectors.is_empty() || vectors.len() > MAX_CHANNELS {
                return Err(ModelError::new(
                    format!("model.{what}"),
                    format!("must define between 1 and {MAX_CHANNELS} {what}s, not {}", vectors.len()),
                ));
            }
            for (i, v) in vectors.iter().enumerate() {
                finite_vec(format!("model.{what}[{i}].vector"), v)?;
            }
            Ok(())
        };
        channels("input", self.inputs.iter().map(|i| i.vector.as_slice()).collect())?;
        channels("output", self.outputs.iter().map(|o| o.vector.as_slice()).collect())?;
        // Every name and unit is written into RPC-III headers (printable ASCII, at most 95
        // bytes), CSV headers (`name [unit]`) and CSV rows: what validates must also write.
        let label = |key: String, what: &str, text: &str, empty_ok: bool| -> Result<(), ModelError> {
            let bad = if text.trim().is_empty() && !empty_ok {
                Some("is empty".to_string())
            } else if text.len() > MAX_LABEL_BYTES {
                Some(format!("is {} bytes long; at most {MAX_LABEL_BYTES} fit a file header", text.len()))
            } else if let Some(c) = text.chars().find(|c| !(' '..='~').contains(c)) {
                Some(format!("holds {c:?}, which is not printable ASCII (RPC-III headers are ASCII)"))
            } else {
                text.chars().find(|c| matches!(c, ',' | '"' | '[' | ']')).map(|c| {
                    format!("holds {c:?}, which would break the CSV files it names (commas, quotes and brackets are refused)")
                })
            };
            match bad {
                Some(m) => Err(ModelError::new(key, format!("{what} {text:?} {m}"))),
                None => Ok(()),
            }
        };
        for (i, c) in self.inputs.iter().enumerate() {
            label(format!("model.input[{i}].name"), "name", &c.name, false)?;
        }
        for (i, c) in self.outputs.iter().enumerate() {
            label(format!("model.output[{i}].name"), "name", &c.name, false)?;
            label(format!("model.output[{i}].unit"), "unit", &c.unit, true)?;
        }
        for (i, e) in self.nonsmooth.iter().enumerate() {
            label(format!("model.nonsmooth[{i}].name"), "name", &e.name, false)?;
        }
        let mut names: Vec<&str> = self.inputs.iter().map(|o| o.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(ModelError::new("model.input", format!("names '{}' twice", w[0])));
        }
        let mut names: Vec<&str> = self.outputs.iter().map(|o| o.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(ModelError::new("model.output", format!("names '{}' twice", w[0])));
        }
        Ok(())
    }

    /// The values of every non-smooth element: ranges, a table increasing in velocity, at most
    /// [`MAX_HYSTERETIC`] Bouc-Wen elements; each problem names `model.nonsmooth[i].<key>`.
    fn validate_nonsmooth(&self, finite_vec: &FiniteVec<'_>) -> Result<(), ModelError> {
        let mut hysteretic = 0;
        for (i, e) in self.nonsmooth.iter().enumerate() {
            let key = |what: &str| format!("model.nonsmooth[{i}].{what}");
            finite_vec(key("coupling"), &e.coupling)?;
            if e.coupling.iter().all(|a| *a == 0.0) {
                return Err(ModelError::new(key("coupling"), "is all zeros: the element would act on nothing"));
            }
            // A value that must be finite and at least `min` (strictly above it when `strict`).
            let at_least = |what: &str, x: f64, min: f64, strict: bool| -> Result<(), ModelError> {
                let ok = x.is_finite() && if strict { x > min } else { x >= min };
                if ok {
                    return Ok(());
                }
                let bound = if strict { format!("greater than {min}") } else { format!("at least {min}") };
                Err(ModelError::new(key(what), format!("must be a finite number {bound}, not {x}")))
            };
            match &e.law {
                Law::Damper { c_compression, c_rebound } => {
                    at_least("c_compression", *c_compression, 0.0, false)?;
                    at_least("c_rebound", *c_rebound, 0.0, false)?;
                }
                Law::DamperTable { velocity, force } => {
                    if velocity.len() < 2 || velocity.len() != force.len() {
                        return Err(ModelError::new(
                            key("table"),
                            format!("must hold at least two [velocity, force] points, not {}", velocity.len()),
                        ));
                    }
                    if let Some(j) = velocity.iter().zip(force).position(|(v, f)| !(v.is_finite() && f.is_finite())) {
                        return Err(ModelError::new(
                            key("table"),
                            format!("point {j} [{}, {}] is not finite", velocity[j], force[j]),
                        ));
                    }
                    if let Some(j) = velocity.windows(2).position(|w| w[1] <= w[0]) {
                        return Err(ModelError::new(
                            key("table"),
                            format!(
                                "must be strictly increasing in velocity, but point {} ({}) does not exceed point {j} ({})",
                                j + 1,
                                velocity[j + 1],
                                velocity[j]
                            ),
                        ));
                    }
                }
                Law::BumpStop { k, gap_compression, gap_rebound } => {
                    at_least("k", *k, 0.0, false)?;
                    if gap_compression.is_none() && gap_rebound.is_none() {
                        return Err(ModelError::new(
                            key("gap_compression"),
                            "or gap_rebound is required: a bump stop without a gap on either side stops nothing",
                        ));
                    }
                    if let Some(g) = gap_compression {
                        at_least("gap_compression", *g, 0.0, false)?;
                    }
                    if let Some(g) = gap_rebound {
                        at_least("gap_rebound", *g, 0.0, false)?;
                    }
                }
                Law::Contact { k, c, preload } => {
                    at_least("k", *k, 0.0, true)?;
                    at_least("c", *c, 0.0, false)?;
                    at_least("preload", *preload, 0.0, false)?;
                }
                Law::BoucWen { k, alpha, a, beta, gamma, n } => {
                    hysteretic += 1;
                    if hysteretic > MAX_HYSTERETIC {
                        return Err(ModelError::new(
                            key("kind"),
                            format!("is one Bouc-Wen element too many: a model holds at most {MAX_HYSTERETIC}"),
                        ));
                    }
                    at_least("k", *k, 0.0, false)?;
                    if !(alpha.is_finite() && (0.0..=1.0).contains(alpha)) {
                        return Err(ModelError::new(key("alpha"), format!("must be between 0 and 1, not {alpha}")));
                    }
                    at_least("a", *a, 0.0, true)?;
                    at_least("beta", *beta, 0.0, true)?;
                    if !(gamma.is_finite() && -beta < *gamma && gamma <= beta) {
                        return Err(ModelError::new(
                            key("gamma"),
                            format!("must satisfy -beta < gamma <= beta (beta = {beta}) so that z stays bounded and the loop dissipates, not {gamma}"),
                        ));
                    }
                    at_least("n", *n, 1.0, false)?;
                }
            }
        }
        Ok(())
    }

    /// Linear stiffness matrix `K = sum k_e a_e a_e^T` (row-major n x n), with every non-smooth
    /// element at its stiffest tangent ([`Law::stiffest`]): the linearisation the step check
    /// needs (a smooth model's is its stiffness matrix).
    pub fn stiffness_matrix(&self) -> Vec<f64> {
        self.outer_sum(|e| e.k, |l| l.stiffest().0)
    }

    /// Damping matrix `C = sum c_e a_e a_e^T` (row-major n x n), non-smooth elements at their
    /// largest tangent damping.
    pub fn damping_matrix(&self) -> Vec<f64> {
        self.outer_sum(|e| e.c, |l| l.stiffest().1)
    }

    fn outer_sum(&self, f: impl Fn(&Element) -> f64, g: impl Fn(&Law) -> f64) -> Vec<f64> {
        let n = self.n_dofs();
        let mut m = vec![0.0; n * n];
        let smooth = self.elements.iter().map(|e| (f(e), &e.coupling));
        for (w, a) in smooth.chain(self.nonsmooth.iter().map(|e| (g(&e.law), &e.coupling))) {
            for r in 0..n {
                for c in 0..n {
                    m[r * n + c] += w * a[r] * a[c];
                }
            }
        }
        m
    }
}
