//! Serialized FMU states: a self-describing, versioned, checksummed byte format that a fresh
//! instance in another process can restore.
//!
//! Layout (all integers little-endian):
//! ```text
//! magic      12 bytes  "ANCFSHELLFMU"
//! version    u32       FORMAT_VERSION
//! length     u64       total length in bytes, checksum included
//! guid       u32 length + UTF-8 bytes (must equal the restoring FMU's GUID)
//! payload    see `put_snapshot`
//! checksum   32 bytes  SHA-256 of everything before it
//! ```
//! Doubles are stored as their IEEE-754 bits, so a restored state is bit-identical.

use super::adapter::{Run, SimSnapshot, Snapshot};
use super::machine::Mode;
use crate::simulation::State;

pub const MAGIC: &[u8; 12] = b"ANCFSHELLFMU";
pub const FORMAT_VERSION: u32 = 5;
/// The largest step or iteration count a state may hold.
const MAX_COUNT: u64 = 1 << 53;

struct W(Vec<u8>);

impl W {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn vec(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }
    fn opt(&mut self, v: Option<f64>) {
        match v {
            Some(x) => {
                self.u8(1);
                self.f64(x);
            }
            None => self.u8(0),
        }
    }
}

struct Rd<'a> {
    b: &'a [u8],
    p: usize,
}

impl<'a> Rd<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.b.len() - self.p < n {
            return Err(format!("truncated state (needs {n} more bytes at offset {})", self.p));
        }
        let s = &self.b[self.p..self.p + n];
        self.p += n;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, each: usize) -> Result<usize, String> {
        let n = self.u64()?;
        let left = (self.b.len() - self.p) as u64;
        if n.saturating_mul(each as u64) > left {
            return Err(format!("corrupted state: a length of {n} at offset {} exceeds the data", self.p - 8));
        }
        Ok(n as usize)
    }
    fn vec(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    fn bool(&mut self) -> Result<bool, String> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(format!("corrupted state: flag value {v}")),
        }
    }
    fn opt(&mut self) -> Result<Option<f64>, String> {
        Ok(if self.bool()? { Some(self.f64()?) } else { None })
    }
}

fn put_snapshot(w: &mut W, s: &Snapshot) {
    w.u8(s.mode as u8);
    put_run(w, &s.run);
    match &s.sim {
        Some(ss) => {
            w.u8(1);
            put_sim(w, ss);
        }
        None => w.u8(0),
    }
}

fn put_run(w: &mut W, r: &Run) {
    w.u8(r.setup_done as u8);
    w.f64(r.start_time);
    w.opt(r.stop_time);
    w.vec(&r.params);
    w.vec(&r.inputs);
    w.f64(r.static_time);
    w.f64(r.last_successful_time);
    w.u8(r.terminated as u8);
    match &r.prepared {
        Some((p, i)) => {
            w.u8(1);
            w.vec(p);
            w.vec(i);
        }
        None => w.u8(0),
    }
    w.u64(r.input_derivatives.len() as u64);
    for &d in &r.input_derivatives {
        w.opt(d);
    }
    match &r.last_inputs {
        Some((t, v)) => {
            w.u8(1);
            w.f64(*t);
            w.vec(v);
        }
        None => w.u8(0),
    }
}

fn put_sim(w: &mut W, ss: &SimSnapshot) {
    let st = &ss.state;
    w.f64(st.t);
    w.vec(&st.x);
    w.vec(&st.v);
    w.vec(&st.a);
    w.u64(st.eas.len() as u64);
    for e in &st.eas {
        for &x in e {
            w.f64(x);
        }
    }
    w.vec(&st.prev_force);
    w.vec(&st.reactions);
    w.f64(st.strain_energy);
    w.vec(&st.inputs);
    w.vec(&st.inputs_prev);
    w.f64(st.h_next);
    w.u64(st.good_steps as u64);
    w.f64(st.response_scale);
    w.vec(&st.past_a[0]);
    w.vec(&st.past_a[1]);
    w.u64(st.past_steps as u64);
    w.f64(st.past_h);
    w.u8(u8::from(st.period_two));
    for c in ss.counters {
        w.u64(c);
    }
}

/// Reads a snapshot and checks what the FMU never saves (non-finite values, inconsistent
/// records); every read is checked against the length of the data.
fn get_snapshot(r: &mut Rd) -> Result<Snapshot, String> {
    let mode = r.u8()?;
    let mode = Mode::from_u8(mode).ok_or_else(|| format!("corrupted state: mode {mode}"))?;
    let run = get_run(r)?;
    let sim = if r.bool()? { Some(get_sim(r)?) } else { None };
    check_run(&run)?;
    if let Some(ss) = &sim {
        check_sim(&ss.state)?;
    }
    Ok(Snapshot { mode, run, sim })
}

fn get_run(r: &mut Rd) -> Result<Run, String> {
    Ok(Run {
        setup_done: r.bool()?,
        start_time: r.f64()?,
        stop_time: r.opt()?,
        params: r.vec()?,
        inputs: r.vec()?,
        static_time: r.f64()?,
        last_successful_time: r.f64()?,
        terminated: r.bool()?,
        prepared: if r.bool()? { Some((r.vec()?, r.vec()?)) } else { None },
        input_derivatives: {
            let n = r.len(1)?;
            (0..n).map(|_| r.opt()).collect::<Result<_, _>>()?
        },
        last_inputs: if r.bool()? { Some((r.f64()?, r.vec()?)) } else { None },
    })
}

fn get_sim(r: &mut Rd) -> Result<SimSnapshot, String> {
    let t = r.f64()?;
    let x = r.vec()?;
    let v = r.vec()?;
    let a = r.vec()?;
    let n = r.len(40)?;
    let mut eas = Vec::with_capacity(n);
    for _ in 0..n {
        let mut e = [0.0; 5];
        for x in &mut e {
            *x = r.f64()?;
        }
        eas.push(e);
    }
    let prev_force = r.vec()?;
    let reactions = r.vec()?;
    let strain_energy = r.f64()?;
    let inputs = r.vec()?;
    let inputs_prev = r.vec()?;
    let h_next = r.f64()?;
    let good_steps = r.u64()?;
    let response_scale = r.f64()?;
    let past_a = [r.vec()?, r.vec()?];
    let past_steps = r.u64()?;
    let past_h = r.f64()?;
    let period_two = r.bool()?;
    let mut counters = [0u64; 6];
    for c in &mut counters {
        *c = r.u64()?;
    }
    // counts the solver increments: no run gets near 2^53 (an overflow would panic or wrap)
    if good_steps > MAX_COUNT || counters.iter().any(|&c| c > MAX_COUNT) {
        return Err(format!("corrupted state: a step or iteration count above {MAX_COUNT}"));
    }
    let good_steps = good_steps as usize;
    if past_steps > 2 {
        return Err(format!("corrupted state: {past_steps} past steps (at most 2 are kept)"));
    }
    let past_steps = past_steps as usize;
    let state = State {
        t,
        x,
        v,
        a,
        eas,
        prev_force,
        reactions,
        strain_energy,
        inputs,
        inputs_prev,
        h_next,
        good_steps,
        response_scale,
        past_a,
        past_steps,
        past_h,
        period_two,
    };
    Ok(SimSnapshot { state, counters })
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn check_run(run: &Run) -> Result<(), String> {
    let all_finite = finite(&[run.start_time, run.static_time, run.last_successful_time])
        && run.stop_time.is_none_or(f64::is_finite)
        && finite(&run.params)
        && finite(&run.inputs)
        && run.prepared.as_ref().is_none_or(|(p, i)| finite(p) && finite(i))
        && run.input_derivatives.iter().all(|d| d.is_none_or(f64::is_finite))
        && run.last_inputs.as_ref().is_none_or(|(t, v)| t.is_finite() && finite(v));
    if !all_finite {
        return Err("corrupted state: non-finite time, parameter or input".into());
    }
    // the preparation record holds the values the simulation was built with: as many as there are
    if run.prepared.as_ref().is_some_and(|(p, i)| p.len() != run.params.len() || i.len() != run.inputs.len()) {
        return Err("corrupted state: the preparation record has another number of parameters or inputs".into());
    }
    let n = run.inputs.len();
    if run.input_derivatives.len() != n || run.last_inputs.as_ref().is_some_and(|(_, v)| v.len() != n) {
        return Err("corrupted state: input derivatives or previous inputs of another number of inputs".into());
    }
    Ok(())
}

/// The FMU never saves a non-finite simulation value (a step that produces one is rolled
/// back): restored, it would give non-finite outputs with fmi2OK.
fn check_sim(st: &State) -> Result<(), String> {
    let ok = finite(&[st.t, st.strain_energy, st.h_next, st.response_scale, st.past_h])
        && [
            &st.x,
            &st.v,
            &st.a,
            &st.prev_force,
            &st.reactions,
            &st.inputs,
            &st.inputs_prev,
            &st.past_a[0],
            &st.past_a[1],
        ]
        .iter()
        .all(|v| finite(v))
        && st.eas.iter().all(|e| finite(e));
    if !ok {
        return Err(
            "corrupted state: non-finite simulation value (time, coordinates, forces, step size, response scale or past accelerations)"
                .into(),
        );
    }
    // the next internal step: a step of zero (or less) would never reach the end of the
    // communication step
    if st.h_next <= 0.0 {
        return Err(format!("corrupted state: next step size {} is not > 0", st.h_next));
    }
    if st.response_scale < 0.0 {
        return Err(format!("corrupted state: response scale {} is negative", st.response_scale));
    }
    Ok(())
}

/// Serializes a snapshot for an FMU with GUID `guid`.
pub(crate) fn encode(s: &Snapshot, guid: &str) -> Vec<u8> {
    let mut w = W(Vec::new());
    w.0.extend_from_slice(MAGIC);
    w.u32(FORMAT_VERSION);
    w.u64(0); // length, patched below
    w.u32(guid.len() as u32);
    w.0.extend_from_slice(guid.as_bytes());
    put_snapshot(&mut w, s);
    let total = (w.0.len() + 32) as u64;
    w.0[16..24].copy_from_slice(&total.to_le_bytes());
    let sum = super::hash::sha256(&w.0);
    w.0.extend_from_slice(&sum);
    w.0
}

/// Checks and decodes serialized bytes; `guid` is the restoring FMU's.
pub(crate) fn decode(b: &[u8], guid: &str) -> Result<Snapshot, String> {
    if b.len() < 12 + 4 + 8 + 4 + 32 {
        return Err(format!("{} bytes are too few for a serialized FMU state", b.len()));
    }
    if &b[..12] != MAGIC {
        return Err("not a serialized state of this FMU (bad magic)".into());
    }
    let mut r = Rd { b, p: 12 };
    let version = r.u32()?;
    if version != FORMAT_VERSION {
        return Err(format!(
            "state format version {version} is not supported (this FMU reads version {FORMAT_VERSION})"
        ));
    }
    let total = r.u64()?;
    if total != b.len() as u64 {
        return Err(format!("the state says it has {total} bytes but {} were given (truncated or padded)", b.len()));
    }
    let body = &b[..b.len() - 32];
    if super::hash::sha256(body)[..] != b[b.len() - 32..] {
        return Err("checksum mismatch: the serialized state is corrupted".into());
    }
    let mut r = Rd { b: body, p: 24 };
    let glen = r.u32()? as usize;
    let g = r.take(glen)?;
    if g != guid.as_bytes() {
        return Err(format!("the state belongs to an FMU with GUID '{}', not '{guid}'", String::from_utf8_lossy(g)));
    }
    let s = get_snapshot(&mut r)?;
    if r.p != body.len() {
        return Err(format!("corrupted state: {} unread bytes", body.len() - r.p));
    }
    Ok(s)
}
