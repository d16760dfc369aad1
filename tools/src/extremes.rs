//! The extremes matrix: scenes at the edges of what users ask for (very thin shells, a huge
//! range of stiffness, nearly incompressible and strongly orthotropic materials, large damping,
//! tiny and huge steps, full roll-up rotations, distorted elements, coarse and fine meshes),
//! each with an analytic reference where one exists. `ancf-shell extremes` runs the whole sweep
//! and prints the tables of docs/extremes.md; tests/extremes.rs runs the fast corners.
//!
//! The work horse is a cantilever strip clamped at x = 0 (every coordinate of the root nodes),
//! along +x with D along +z, loaded at its tip edge. With nu = 0 (or a narrow strip) its
//! references are beam theory: Timoshenko for small deflections, the elastica for large ones.

use ancf_shell::scene::Scene;
use ancf_shell::Simulation;
use serde_json::{json, Value};
use std::time::Instant;

/// A cantilever strip (SI units).
#[derive(Clone, Debug)]
pub struct Strip {
    pub length: f64,
    pub width: f64,
    pub thickness: f64,
    pub nx: usize,
    pub ny: usize,
    /// Young's modulus (Pa), Poisson ratio, density (kg/m^3) of an isotropic strip.
    pub e: f64,
    pub nu: f64,
    pub rho: f64,
    /// Orthotropic instead: (Ex, Ey, Ez) with nu_xy = nu_xz = nu_yz = `nu` and G = Ey / 2.6,
    /// and the ply angle (deg).
    pub ortho: Option<([f64; 3], f64)>,
    pub ans: bool,
    pub eas: bool,
    /// Interior element lines are sheared by this angle (deg) from the y direction, so the
    /// interior elements are parallelograms of this skew.
    pub skew_deg: f64,
    /// Tip width / root width (a linear taper).
    pub taper: f64,
    pub load_steps: usize,
}

impl Default for Strip {
    fn default() -> Self {
        Strip {
            length: 1.0,
            width: 0.1,
            thickness: 0.01,
            nx: 8,
            ny: 1,
            e: 2.1e8,
            nu: 0.0,
            rho: 500.0,
            ortho: None,
            ans: true,
            eas: true,
            skew_deg: 0.0,
            taper: 1.0,
            load_steps: 1,
        }
    }
}

/// What acts on the tip edge (totals over the edge).
#[derive(Clone, Copy, Debug)]
pub enum TipLoad {
    /// A dead force (N), spread as a uniform line load.
    Force([f64; 3]),
    /// A couple about -y (N m) bending the strip up towards +z, split over the tip nodes.
    Moment(f64),
}

impl Strip {
    /// Bending stiffness E I about the width axis (N m^2), with the modulus along the strip.
    pub fn ei(&self) -> f64 {
        self.e_along() * self.width * self.thickness.powi(3) / 12.0
    }

    /// The modulus along the strip (Pa).
    pub fn e_along(&self) -> f64 {
        match self.ortho {
            None => self.e,
            Some((e, angle)) => {
                // uniaxial stress along x of a ply at `angle`: 1/E = c^4/Ex + s^4/Ey + c^2 s^2 (1/G - 2 nu/Ex)
                let (s, c) = angle.to_radians().sin_cos();
                let g = e[1] / 2.6;
                1.0 / (c.powi(4) / e[0] + s.powi(4) / e[1] + c * c * s * s * (1.0 / g - 2.0 * self.nu / e[0]))
            }
        }
    }

    /// Transverse shear modulus (Pa) of the strip.
    fn g_shear(&self) -> f64 {
        match self.ortho {
            None => self.e / (2.0 * (1.0 + self.nu)),
            Some((e, _)) => e[1] / 2.6,
        }
    }

    /// Tip deflection (m) under a small transverse tip force `p` (N), Timoshenko beam
    /// (shear factor 5/6), integrated over the taper.
    pub fn timoshenko_tip(&self, p: f64) -> f64 {
        let n = 2000;
        let l = self.length;
        let mut w = 0.0;
        for k in 0..=n {
            let x = l * k as f64 / n as f64;
            let b = self.width * (1.0 + (self.taper - 1.0) * x / l);
            let ei = self.e_along() * b * self.thickness.powi(3) / 12.0;
            let ga = 5.0 / 6.0 * self.g_shear() * b * self.thickness;
            let f = p * (l - x).powi(2) / ei + p / ga;
            let wt = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w += wt * f;
        }
        w * l / n as f64 / 3.0
    }

    /// The scene: static analysis with `load_steps` increments, outputs tip.x/z (the tip node
    /// at y = 0) and tip.Dx/Dz (its gradient).
    pub fn scene(&self, load: TipLoad) -> Value {
        let (l, b) = (self.length, self.width);
        let material = match self.ortho {
            None => json!({ "isotropic": { "E": self.e, "nu": self.nu, "rho": self.rho } }),
            Some((e, _)) => {
                let g = e[1] / 2.6;
                json!({ "orthotropic": { "E": e, "nu": [self.nu, self.nu, self.nu], "G": [g, g, g], "rho": self.rho } })
            }
        };
        let angle = self.ortho.map(|o| o.1).unwrap_or(0.0);
        let mesh = if self.skew_deg == 0.0 && self.taper == 1.0 {
            json!({ "plate": { "length_x": l, "length_y": b, "nx": self.nx, "ny": self.ny } })
        } else {
            let t = self.skew_deg.to_radians().tan();
            let mut nodes = Vec::new();
            for j in 0..=self.ny {
                for i in 0..=self.nx {
                    let x0 = l * i as f64 / self.nx as f64;
                    let w = b * (1.0 + (self.taper - 1.0) * x0 / l);
                    let y = (j as f64 / self.ny as f64 - 0.5) * w + b / 2.0;
                    let interior = i > 0 && i < self.nx;
                    let x = if interior { x0 + (y - b / 2.0) * t } else { x0 };
                    nodes.push(json!({ "position": [x, y, 0.0], "gradient": [0.0, 0.0, 1.0] }));
                }
            }
            let n = |i: usize, j: usize| j * (self.nx + 1) + i;
            let mut elements = Vec::new();
            for j in 0..self.ny {
                for i in 0..self.nx {
                    elements.push(json!([n(i, j), n(i + 1, j), n(i + 1, j + 1), n(i, j + 1)]));
                }
            }
            json!({ "explicit": { "nodes": nodes, "elements": elements } })
        };
        let tip_width = b * self.taper;
        let loads = match load {
            TipLoad::Force(f) => json!([{ "edge_load": { "set": "tip", "force_per_length":
                [f[0] / tip_width, f[1] / tip_width, f[2] / tip_width], "profile": { "constant": 1.0 } } }]),
            TipLoad::Moment(m) => {
                let per = m / (self.ny + 1) as f64;
                json!([{ "nodal_moment": { "set": "tip", "moment": [0.0, -per, 0.0], "profile": { "constant": 1.0 } } }])
            }
        };
        let y0 = b / 2.0 - tip_width / 2.0;
        json!({
            "name": "strip",
            "mesh": mesh,
            "materials": { "m": material },
            "layers": [ { "material": "m", "thickness": self.thickness, "angle_deg": angle } ],
            "element": { "ans": self.ans, "eas": self.eas },
            "node_sets": {
                "clamp": { "box": { "min": [-1e-9, -1e9, -1e9], "max": [1e-9, 1e9, 1e9] } },
                "tip": { "box": { "min": [l - 1e-9, -1e9, -1e9], "max": [l + 1e-9, 1e9, 1e9] } },
                "tip_node": { "nearest": [l, y0, 0.0] }
            },
            "constraints": [ { "fix": { "name": "clamp", "set": "clamp", "dofs": "all" } } ],
            "loads": loads,
            "outputs": [
                { "name": "tip.x", "quantity": "position", "set": "tip_node", "component": "x" },
                { "name": "tip.z", "quantity": "position", "set": "tip_node", "component": "z" },
                { "name": "tip.Dx", "quantity": "gradient", "set": "tip_node", "component": "x" },
                { "name": "tip.Dz", "quantity": "gradient", "set": "tip_node", "component": "z" }
            ],
            "analysis": { "static": { "load_steps": self.load_steps, "max_iterations": 50 } }
        })
    }
}

/// The outcome of one cell.
#[derive(Clone, Debug)]
pub struct Run {
    /// (load factor or time, outputs) per increment or output row.
    pub rows: Vec<(f64, Vec<f64>)>,
    pub newton_iterations: usize,
    pub cutbacks: usize,
    pub steps: usize,
    pub seconds: f64,
    /// The error message when the scene was refused or the solve stopped.
    pub error: Option<String>,
}

impl Run {
    /// The last row's outputs (NaN when there is none).
    pub fn last(&self) -> Vec<f64> {
        self.rows.last().map(|r| r.1.clone()).unwrap_or_else(|| vec![f64::NAN; 8])
    }
    pub fn finite(&self) -> bool {
        self.rows.iter().all(|r| r.1.iter().all(|v| v.is_finite()))
    }
}

/// Builds and runs a scene (static or dynamic), never panicking: refusals and failures come
/// back as `error`.
pub fn run_scene(value: Value) -> Run {
    let t0 = Instant::now();
    let mut out = Run { rows: Vec::new(), newton_iterations: 0, cutbacks: 0, steps: 0, seconds: 0.0, error: None };
    let sim = Scene::from_value(value)
        .map_err(|e| e.to_string())
        .and_then(|s| Simulation::new(&s).map_err(|e| e.to_string()));
    let mut sim = match sim {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(e);
            return out;
        }
    };
    let r = ancf_shell::run::run(&mut sim, |_| {});
    match r {
        Ok(r) => out.rows = r.rows,
        Err(e) => out.error = Some(e.to_string()),
    }
    out.newton_iterations = sim.stats.newton_iterations;
    out.cutbacks = sim.stats.cutbacks;
    out.steps = sim.stats.steps;
    out.seconds = t0.elapsed().as_secs_f64();
    out
}

/// Tip position (x, z) and tangent angle (rad) of an inextensible, shear-rigid cantilever of
/// length `l` and stiffness `ei` under a dead tip force (fx, fz): the elastica, by shooting on the
/// root moment (RK4) from the guess `m0`. Returns (x, z, angle, root moment).
pub fn elastica_force(l: f64, ei: f64, fx: f64, fz: f64, m0: f64) -> (f64, f64, f64, f64) {
    // state: theta, m, x, z; theta' = m / EI, m' = -(cos theta fz - sin theta fx)
    let shoot = |m0: f64| {
        let n = 4000;
        let h = l / n as f64;
        let f = |y: [f64; 4]| [y[1] / ei, -(y[0].cos() * fz - y[0].sin() * fx), y[0].cos(), y[0].sin()];
        let mut y = [0.0, m0, 0.0, 0.0];
        for _ in 0..n {
            let k1 = f(y);
            let a = |k: &[f64; 4], s: f64| [y[0] + s * k[0], y[1] + s * k[1], y[2] + s * k[2], y[3] + s * k[3]];
            let k2 = f(a(&k1, h / 2.0));
            let k3 = f(a(&k2, h / 2.0));
            let k4 = f(a(&k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        y
    };
    let mut m = m0;
    for _ in 0..60 {
        let y = shoot(m);
        let dm = 1e-7 * (m.abs() + ei / l);
        let d = (shoot(m + dm)[1] - y[1]) / dm;
        let step = y[1] / d;
        m -= step;
        if step.abs() < 1e-13 * (m.abs() + ei / l) {
            break;
        }
    }
    let y = shoot(m);
    (y[2], y[3], y[0], m)
}

/// Formats a number for the tables.
fn num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() >= 1e-3 && v.abs() < 1e4 {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn pct(err: f64) -> String {
    if err.is_finite() {
        format!("{:.3} %", 100.0 * err)
    } else {
        "—".into()
    }
}

fn status(r: &Run) -> String {
    match &r.error {
        Some(e) => format!("stopped: {}", e.replace('|', "/")),
        None if r.finite() => "ok".into(),
        None => "NON-FINITE".into(),
    }
}

/// A markdown table.
struct Table {
    head: Vec<&'static str>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(head: &[&'static str]) -> Self {
        Table { head: head.to_vec(), rows: Vec::new() }
    }
    fn row(&mut self, r: Vec<String>) {
        self.rows.push(r);
    }
    fn print(&self) {
        println!("| {} |", self.head.join(" | "));
        println!("|{}", "---|".repeat(self.head.len()));
        for r in &self.rows {
            println!("| {} |", r.join(" | "));
        }
        println!();
    }
}

/// Small-deflection tip deflection of `s` against Timoshenko (relative error), with the run.
pub fn linear_tip(s: &Strip) -> (f64, f64, Run) {
    let w_ref = s.timoshenko_tip(1.0);
    // a load giving a deflection of 1e-4 of the length: the linear range
    let p = 1e-4 * s.length / w_ref;
    let r = run_scene(s.scene(TipLoad::Force([0.0, 0.0, p])));
    let w = r.last()[1] / p;
    (w, (w - w_ref) / w_ref, r)
}

/// The full circle: the end moment 2 pi EI / L in `load_steps` increments. Returns the largest
/// tip position error over the increments relative to L, and the run.
pub fn roll_up(s: &Strip) -> (f64, Run) {
    let m = 2.0 * std::f64::consts::PI * s.ei() / s.length;
    let r = run_scene(s.scene(TipLoad::Moment(m)));
    let mut worst: f64 = if r.rows.is_empty() { f64::NAN } else { 0.0 };
    for (lambda, o) in &r.rows {
        let k = lambda * m / s.ei();
        let (x, z) = ((k * s.length).sin() / k, (1.0 - (k * s.length).cos()) / k);
        worst = worst.max(((o[0] - x).powi(2) + (o[1] - z).powi(2)).sqrt() / s.length);
    }
    (worst, r)
}

/// A dead end force `p` (N) pointing at `angle_deg` from +x towards +z (135 = back and up),
/// in `load_steps` increments against the elastica. Returns the largest tip position error
/// relative to L, the final tip angle (deg) of the model and of the elastica, and the run.
pub fn end_force(s: &Strip, p: f64, angle_deg: f64) -> (f64, f64, f64, Run) {
    let (sa, ca) = angle_deg.to_radians().sin_cos();
    let r = run_scene(s.scene(TipLoad::Force([p * ca, 0.0, p * sa])));
    let mut worst: f64 = if r.rows.is_empty() { f64::NAN } else { 0.0 };
    let mut m0 = 0.0;
    let mut ref_angle = f64::NAN;
    for (lambda, o) in &r.rows {
        let (x, z, th, m) = elastica_force(s.length, s.ei(), lambda * p * ca, lambda * p * sa, m0);
        m0 = m;
        ref_angle = th.to_degrees();
        worst = worst.max(((o[0] - x).powi(2) + (o[1] - z).powi(2)).sqrt() / s.length);
    }
    let o = r.last();
    // D = (-sin theta, 0, cos theta) for a section turned by theta towards +z
    let angle = (-o[2]).atan2(o[3]).to_degrees();
    let angle = if angle < -90.0 { angle + 360.0 } else { angle };
    (worst, angle, ref_angle, r)
}

/// The bundled Iso plate scene (dynamic, Chrono-compatible) with changes.
fn iso_plate(changes: &[(&str, Value)]) -> Value {
    let text = include_str!("../../fmu/scenes/iso_plate.json");
    let mut v: Value = serde_json::from_str(text).expect("bundled scene");
    for (pointer, x) in changes {
        if let Some(slot) = v.pointer_mut(pointer) {
            *slot = x.clone();
        } else {
            // a new key in an existing object
            let (parent, key) = pointer.rsplit_once('/').expect("pointer");
            v.pointer_mut(parent).and_then(|p| p.as_object_mut()).expect("parent").insert(key.into(), x.clone());
        }
    }
    v
}

/// Runs the sweep and prints the tables of docs/extremes.md. `quick` trims the slowest cells.
pub fn sweep(quick: bool) {
    let profile = if cfg!(debug_assertions) { "dev profile, opt-level 2" } else { "release build" };
    println!(
        "Generated by `ancf-shell extremes{}` ({profile}) on {}, one thread; wall times are of a \
         shared, noisy 2-core VM.\n",
        if quick { " --quick" } else { "" },
        crate::bench::cpu_name()
    );

    println!("### 1. Thickness and locking (static, small deflection; Timoshenko reference)\n");
    let mut t = Table::new(&["h / L", "ANS", "EAS", "w / w_Timoshenko", "error", "Newton its", "s", "status"]);
    for hl in [1e-1, 1e-2, 1e-3, 1e-4] {
        for (ans, eas) in [(true, true), (true, false), (false, true), (false, false)] {
            let s = Strip { thickness: hl, ans, eas, ..Strip::default() };
            let (w, err, r) = linear_tip(&s);
            t.row(vec![
                num(hl),
                ans.to_string(),
                eas.to_string(),
                num(w / s.timoshenko_tip(1.0)),
                pct(err),
                r.newton_iterations.to_string(),
                format!("{:.2}", r.seconds),
                status(&r),
            ]);
        }
    }
    t.print();

    println!("### 2. Stiffness range (static, load scaled with E: the normalised deflection must not change)\n");
    let mut t = Table::new(&["E (Pa)", "w E / (P L^3)", "error vs Timoshenko", "Newton its", "status"]);
    for e in [1e3, 1e6, 1e9, 1e12] {
        let s = Strip { e, ..Strip::default() };
        let (w, err, r) = linear_tip(&s);
        t.row(vec![num(e), num(w * e / s.length.powi(3)), pct(err), r.newton_iterations.to_string(), status(&r)]);
    }
    t.print();

    println!("### 3. Poisson ratio (static; a narrow strip, b = L/10, against the beam with E)\n");
    let mut t = Table::new(&["nu", "mesh", "EAS", "w / w_beam", "error", "status"]);
    for nu in [0.0, 0.3, 0.45, 0.49, 0.499] {
        for (nx, ny) in [(8, 1), (16, 4)] {
            for eas in [true, false] {
                let s = Strip { nu, eas, nx, ny, ..Strip::default() };
                let (_, err, r) = linear_tip(&s);
                t.row(vec![num(nu), format!("{nx} x {ny}"), eas.to_string(), num(1.0 + err), pct(err), status(&r)]);
            }
        }
    }
    t.print();

    println!("### 4. Orthotropic strips (static; Ex/Ey, ply angle; beam with the modulus along the strip)\n");
    let mut t = Table::new(&["Ex / Ey", "ply angle", "mesh", "E along (Pa)", "w / w_beam", "error", "status"]);
    for ratio in [1.0, 10.0, 100.0] {
        for angle in [0.0, 45.0, 90.0] {
            let meshes: &[(usize, usize)] = if angle == 45.0 { &[(8, 1), (16, 4), (32, 8)] } else { &[(8, 1)] };
            for &(nx, ny) in meshes {
                let ey = 2.1e8 / ratio;
                let s = Strip { ortho: Some(([2.1e8, ey, ey], angle)), nu: 0.0, nx, ny, ..Strip::default() };
                let (_, err, r) = linear_tip(&s);
                t.row(vec![
                    num(ratio),
                    format!("{angle}"),
                    format!("{nx} x {ny}"),
                    num(s.e_along()),
                    num(1.0 + err),
                    pct(err),
                    status(&r),
                ]);
            }
        }
    }
    t.print();

    println!("### 5. Large rotation: roll-up into a full circle by an end moment M = 2 pi EI / L (elastica)\n");
    let mut t = Table::new(&["elements", "load steps", "max tip error / L", "Newton its", "cut-backs", "s", "status"]);
    for (nx, steps) in [(16, 8), (32, 8), (32, 16), (64, 16)] {
        let s = Strip { nx, load_steps: steps, ..Strip::default() };
        let (err, r) = roll_up(&s);
        t.row(vec![
            nx.to_string(),
            steps.to_string(),
            num(err),
            r.newton_iterations.to_string(),
            r.cutbacks.to_string(),
            format!("{:.2}", r.seconds),
            status(&r),
        ]);
    }
    t.print();

    println!("### 6. Large rotation: a dead end force pointing back and up (135 deg), P L^2 / EI = 10 (elastica)\n");
    let mut t = Table::new(&[
        "elements",
        "tip angle",
        "elastica angle",
        "max tip error / L",
        "Newton its",
        "cut-backs",
        "status",
    ]);
    for nx in [8, 16, 32] {
        let s = Strip { nx, load_steps: 10, ..Strip::default() };
        let p = 10.0 * s.ei() / s.length.powi(2);
        let (err, ang, ref_ang, r) = end_force(&s, p, 135.0);
        t.row(vec![
            nx.to_string(),
            format!("{ang:.2} deg"),
            format!("{ref_ang:.2} deg"),
            num(err),
            r.newton_iterations.to_string(),
            r.cutbacks.to_string(),
            status(&r),
        ]);
    }
    t.print();

    println!("### 7. Distorted elements (static, small deflection; Timoshenko reference)\n");
    let mut t = Table::new(&["mesh", "distortion", "w / w_Timoshenko", "error", "status"]);
    for skew in [0.0, 30.0, 45.0, 60.0] {
        let s = Strip { width: 0.05, nx: 8, skew_deg: skew, ..Strip::default() };
        let (_, err, r) = linear_tip(&s);
        t.row(vec!["8 x 1, b = L/20".into(), format!("skew {skew} deg"), num(1.0 + err), pct(err), status(&r)]);
    }
    for (nx, ny, w) in [(8, 8, 1.0), (100, 1, 1.0), (16, 16, 0.01), (8, 1, 0.01), (1, 100, 1.0)] {
        let s = Strip { width: w, nx, ny, ..Strip::default() };
        let aspect = (s.length / nx as f64) / (w / ny as f64);
        let (_, err, r) = linear_tip(&s);
        t.row(vec![
            format!("{nx} x {ny}, b = {w} L"),
            format!("aspect {}", num(aspect)),
            num(1.0 + err),
            pct(err),
            status(&r),
        ]);
    }
    for taper in [0.5, 0.2] {
        for nx in [8, 32] {
            let s = Strip { width: 0.1, nx, ny: 2, taper, ..Strip::default() };
            let (_, err, r) = linear_tip(&s);
            t.row(vec![format!("{nx} x 2"), format!("taper {taper}"), num(1.0 + err), pct(err), status(&r)]);
        }
    }
    t.print();

    println!("### 8. Mesh size (the Iso plate solved statically, -50 N corner load)\n");
    let mut t = Table::new(&["mesh", "unknowns", "tip z (m)", "vs 64x64", "Newton its", "s", "status"]);
    let sizes: &[usize] = if quick { &[1, 2, 4, 8, 16, 32, 64] } else { &[1, 2, 4, 8, 16, 32, 64, 128] };
    let mut results = Vec::new();
    for &n in sizes {
        let text = include_str!("../../fmu/scenes/iso_plate_static.json");
        let mut v: Value = serde_json::from_str(text).expect("bundled scene");
        v["mesh"]["plate"]["nx"] = json!(n);
        v["mesh"]["plate"]["ny"] = json!(n);
        let r = run_scene(v);
        results.push((n, r));
    }
    let fine = results.iter().find(|(n, _)| *n == 64).map(|(_, r)| r.last()[2]).unwrap_or(f64::NAN);
    for (n, r) in &results {
        let z = r.last()[2];
        t.row(vec![
            format!("{n} x {n}"),
            (6 * (n + 1) * (n + 1) - 6 * (n + 1)).to_string(),
            num(z),
            pct((z - fine) / fine),
            r.newton_iterations.to_string(),
            format!("{:.2}", r.seconds),
            status(r),
        ]);
    }
    t.print();

    println!("### 9. Damping (the Iso plate, dynamic, 5 s; the end state against the static deflection)\n");
    let st = {
        let text = include_str!("../../fmu/scenes/iso_plate_static.json");
        run_scene(serde_json::from_str(text).expect("bundled scene")).last()[2]
    };
    let mut t = Table::new(&[
        "damping (s)",
        "integrator",
        "tip z at 5 s",
        "vs static",
        "Newton its / step",
        "cut-backs",
        "status",
    ]);
    // integrator: 0 Chrono-compatible (the bundled scene), 1 the default, 2 full Newton
    let names = ["Chrono-compatible (alpha 0)", "default (alpha -0.05, Jacobian reuse)", "default, full Newton"];
    let cells = [(0.0, 0), (0.0, 1), (0.0, 2), (0.001, 1), (0.08, 0), (0.08, 1), (1.0, 1), (10.0, 1)];
    for (a, mode) in cells {
        let mut changes = vec![
            ("/structural_damping", json!(a)),
            ("/analysis/dynamic/t_end", json!(5.0)),
            ("/analysis/dynamic/output_interval", json!(0.5)),
        ];
        match mode {
            1 => changes.push(("/analysis/dynamic/integrator", json!({}))),
            2 => changes.push(("/analysis/dynamic/integrator", json!({ "jacobian": "every_iteration" }))),
            _ => {}
        }
        let r = run_scene(iso_plate(&changes));
        let z = r.last()[2];
        t.row(vec![
            num(a),
            names[mode].to_string(),
            num(z),
            pct((z - st) / st),
            format!("{:.2}", r.newton_iterations as f64 / r.steps.max(1) as f64),
            r.cutbacks.to_string(),
            status(&r),
        ]);
    }
    t.print();

    println!("### 10. Internal step size (the Iso plate, default HHT, tip z at 0.1 s against the smallest dt)\n");
    let mut t = Table::new(&[
        "dt (s)",
        "steps",
        "tip z at 0.1 s",
        "error (m)",
        "Newton its / step",
        "cut-backs",
        "s",
        "status",
    ]);
    let dts: &[f64] = if quick { &[1e-5, 1e-4, 1e-3, 1e-2, 1e-1] } else { &[1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1] };
    let mut reference = f64::NAN;
    for &dt in dts {
        let r = run_scene(iso_plate(&[
            ("/analysis/dynamic/t_end", json!(0.1)),
            ("/analysis/dynamic/dt", json!(dt)),
            ("/analysis/dynamic/output_interval", json!(0.1)),
            ("/analysis/dynamic/integrator", json!({})),
        ]));
        let z = r.last()[2];
        if reference.is_nan() {
            reference = z;
        }
        t.row(vec![
            num(dt),
            r.steps.to_string(),
            num(z),
            num((z - reference).abs()),
            format!("{:.2}", r.newton_iterations as f64 / r.steps.max(1) as f64),
            r.cutbacks.to_string(),
            format!("{:.2}", r.seconds),
            status(&r),
        ]);
    }
    t.print();
    println!("(the first row is the reference)\n");

    println!("### 11. Stiffness range in dynamics (the Iso plate under gravity instead of the load, 0.5 s, dt 1e-3)\n");
    let mut t = Table::new(&["E (Pa)", "tip z at 0.5 s", "Newton its / step", "cut-backs", "status"]);
    for e in [1e3, 1e6, 1e9, 1e12] {
        let r = run_scene(iso_plate(&[
            ("/materials/steel_like/isotropic/E", json!(e)),
            ("/loads", json!([])),
            ("/gravity", json!([0.0, 0.0, -9.81])),
            ("/analysis/dynamic/t_end", json!(0.5)),
            ("/analysis/dynamic/output_interval", json!(0.5)),
            ("/analysis/dynamic/integrator", json!({})),
        ]));
        t.row(vec![
            num(e),
            num(r.last()[2]),
            format!("{:.2}", r.newton_iterations as f64 / r.steps.max(1) as f64),
            r.cutbacks.to_string(),
            status(&r),
        ]);
    }
    t.print();
}
