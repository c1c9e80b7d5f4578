//! Plant-session bindings: `PlantSession` (one stateful plant, `auv_core::plant_session`),
//! `VecPlantSession` (many plants stepped in one call) and `PlantCheckpoint`. The GIL is
//! released around every step.

use crate::{guarded, parse, status_dict, BindResult, ParameterError};
use auv_core::plant_session::{state_columns, AnyPlant};
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Intervals `step_n` steps between two looks at Ctrl-C (about 4 ms at 1 µs a step).
const STEP_N_CHUNK: usize = 4096;

/// (obs, t, ok) of a Gymnasium vector step.
type ObsOut<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
);

/// (states, ok) of a vector step.
type StepOut<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<bool>>);

fn columns(p: &AnyPlant) -> Vec<(&'static str, usize)> {
    let (n, m) = p.dims();
    state_columns(n, m)
}

fn state_vec(p: &AnyPlant) -> Vec<f64> {
    let mut v = vec![0.0; p.width()];
    p.write_state(&mut v);
    v
}

/// The Gymnasium observation of a plant, written into `out` (length 3 n + m, float32):
/// [e, z1, ν, u_applied / u_scale] with e = η_meas − η_d (angles as smallest signed angles),
/// z1 = η_meas − η_R. `scratch` holds the flat state.
fn write_obs(p: &AnyPlant, inv_scale: &[f64], scratch: &mut [f64], out: &mut [f32]) {
    let (n, m) = p.dims();
    p.write_state(scratch);
    // offsets of the flat state (plant_session::state_columns): the measured η (η̂ with a
    // kit) and ν̂, never the true state
    let (eta_meas, eta_d, eta_r, ua) = (1 + 2 * n, 1 + 3 * n, 1 + 4 * n, 1 + 6 * n);
    let nu = 1 + 7 * n + 2 * m + 3;
    for i in 0..n {
        let e = scratch[eta_meas + i] - scratch[eta_d + i];
        let e = if auv_core::guidance::is_angle(n, i) {
            auv_core::guidance::ssa(e)
        } else {
            e
        };
        out[i] = e as f32;
        out[n + i] = (scratch[eta_meas + i] - scratch[eta_r + i]) as f32;
        out[2 * n + i] = scratch[nu + i] as f32;
    }
    for j in 0..m {
        out[3 * n + j] = (scratch[ua + j] * inv_scale[j]) as f32;
    }
}

/// A saved plant session (every internal state); restore it with `set_state`.
#[pyclass(name = "PlantCheckpoint", module = "auvftc._core", frozen)]
pub struct PlantCheckpoint {
    inner: AnyPlant,
}

#[pymethods]
impl PlantCheckpoint {
    /// Time (s) of the checkpoint.
    #[getter]
    fn t(&self) -> f64 {
        self.inner.t()
    }
}

/// PlantSession(scenario_json): the scenario's plant (controller ignored), stepped by the
/// caller one control interval per `step`.
#[pyclass(name = "PlantSession", module = "auvftc._core")]
pub struct PlantSession {
    inner: AnyPlant,
}

#[pymethods]
impl PlantSession {
    #[new]
    fn new(py: Python<'_>, scenario_json: &str) -> BindResult<Self> {
        let cfg = parse(scenario_json)?;
        let inner = py.detach(|| guarded(|| AnyPlant::new(&cfg)))?;
        Ok(PlantSession { inner })
    }

    /// (n_dof, n_thrusters).
    #[getter]
    fn dims(&self) -> (usize, usize) {
        self.inner.dims()
    }

    /// The state vector's columns, ((name, width), ...).
    #[getter]
    fn columns(&self) -> Vec<(&'static str, usize)> {
        columns(&self.inner)
    }

    /// Control interval T (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// Status dict (status, message, ...), as a run's.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        status_dict(py, self.inner.status())
    }

    /// reset(seed) -> state: t = 0, the scenario's initial state, the random streams of `seed`.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> BindResult<Bound<'py, PyArray1<f64>>> {
        let p = &mut self.inner;
        let v = py.detach(|| guarded(|| p.reset(seed).map(|_| state_vec(p))))?;
        Ok(PyArray1::from_vec(py, v))
    }

    /// state() -> the flat state now.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, state_vec(&self.inner))
    }

    /// step(u_cmd) -> (state, ok): one interval under the thrust commands (N); ok is False
    /// when the plant diverged on this step (see `status`).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u_cmd: PyReadonlyArray1<'py, f64>,
    ) -> BindResult<(Bound<'py, PyArray1<f64>>, bool)> {
        let src = u_cmd.as_slice()?;
        let (n, m) = (src.len(), self.inner.dims().1);
        if n != m {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `u_cmd` = {n} values: expected {m} thrust commands (N), one per thruster"
            ))
            .into());
        }
        let mut u = [0.0; 8];
        u[..n].copy_from_slice(src);
        let p = &mut self.inner;
        let (v, ok) = py.detach(|| {
            guarded(|| {
                let ok = p.step(&u[..n])?;
                Ok::<_, auv_core::AuvError>((state_vec(p), ok))
            })
        })?;
        Ok((PyArray1::from_vec(py, v), ok))
    }

    /// step_n(u_block (k, thrusters)) -> states (done, width): many intervals in one call;
    /// stops after the interval where the plant diverged.
    fn step_n<'py>(
        &mut self,
        py: Python<'py>,
        u_block: PyReadonlyArray2<'py, f64>,
    ) -> BindResult<Bound<'py, PyArray2<f64>>> {
        let m = self.inner.dims().1;
        let shape = u_block.shape().to_vec();
        if shape[1] != m {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `u_block` = an array of shape {shape:?}: expected shape (intervals, {m})"
            ))
            .into());
        }
        let src = u_block.as_slice()?;
        let w = self.inner.width();
        let rows = src.len() / m.max(1);
        let mut out: Vec<f64> = guarded(|| {
            auv_core::memory::vec_with_capacity(
                rows * w,
                "the states of step_n",
                "step the plant in smaller blocks",
            )
        })?;
        out.resize(rows * w, 0.0);
        // stepped in chunks without the GIL; Ctrl-C is looked at between chunks (a chunk is
        // a few ms), and the plant keeps the intervals already stepped
        let mut done = 0;
        while done < rows {
            let n = STEP_N_CHUNK.min(rows - done);
            let p = &mut self.inner;
            let (src_c, out_c) = (
                &src[done * m..(done + n) * m],
                &mut out[done * w..(done + n) * w],
            );
            let k = py.detach(|| guarded(|| p.step_n(src_c, out_c)))?;
            done += k;
            if k < n {
                break;
            }
            py.check_signals()?;
        }
        out.truncate(done * w);
        Ok(PyArray1::from_vec(py, out).reshape([done, w])?)
    }

    /// get_state() -> PlantCheckpoint: every internal state, to restore with `set_state`.
    fn get_state(&self) -> PlantCheckpoint {
        PlantCheckpoint {
            inner: self.inner.clone(),
        }
    }

    /// set_state(checkpoint): restore a checkpoint of a session of the same dimensions.
    fn set_state(&mut self, checkpoint: &PlantCheckpoint) -> BindResult<()> {
        if checkpoint.inner.dims() != self.inner.dims() {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `checkpoint` = a plant of dims {:?}: expected dims {:?}",
                checkpoint.inner.dims(),
                self.inner.dims()
            ))
            .into());
        }
        self.inner = checkpoint.inner.clone();
        Ok(())
    }
}

/// VecPlantSession(scenario_jsons): one plant per scenario (all of the same dimensions),
/// stepped together in one call.
#[pyclass(name = "VecPlantSession", module = "auvftc._core")]
pub struct VecPlantSession {
    plants: Vec<AnyPlant>,
    dims: (usize, usize),
}

impl VecPlantSession {
    fn build(py: Python<'_>, json: &str, dims: Option<(usize, usize)>) -> BindResult<AnyPlant> {
        let cfg = parse(json)?;
        let p = py.detach(|| guarded(|| AnyPlant::new(&cfg)))?;
        if let Some(d) = dims {
            if p.dims() != d {
                return Err(ParameterError::new_err(format!(
                    "invalid parameter `scenario` = a plant of dims {:?}: expected dims {d:?} (every plant of a vector alike)",
                    p.dims()
                ))
                .into());
            }
        }
        Ok(p)
    }
}

#[pymethods]
impl VecPlantSession {
    #[new]
    fn new(py: Python<'_>, scenario_jsons: Vec<String>) -> BindResult<Self> {
        if scenario_jsons.is_empty() {
            return Err(ParameterError::new_err(
                "invalid parameter `scenarios` = an empty list: expected at least one scenario",
            )
            .into());
        }
        let first = Self::build(py, &scenario_jsons[0], None)?;
        let dims = first.dims();
        let mut plants = vec![first];
        for j in &scenario_jsons[1..] {
            plants.push(Self::build(py, j, Some(dims))?);
        }
        Ok(VecPlantSession { plants, dims })
    }

    /// Number of plants.
    fn __len__(&self) -> usize {
        self.plants.len()
    }

    /// (n_dof, n_thrusters).
    #[getter]
    fn dims(&self) -> (usize, usize) {
        self.dims
    }

    /// The state vector's columns, ((name, width), ...).
    #[getter]
    fn columns(&self) -> Vec<(&'static str, usize)> {
        columns(&self.plants[0])
    }

    /// reset(i, seed, scenario_json=None) -> state of plant i: restart it (with a new scenario
    /// of the same dimensions if given, e.g. a new episode's randomized one).
    #[pyo3(signature = (i, seed, scenario_json = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        i: usize,
        seed: u64,
        scenario_json: Option<&str>,
    ) -> BindResult<Bound<'py, PyArray1<f64>>> {
        if i >= self.plants.len() {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `i` = {i}: expected an index below {}",
                self.plants.len()
            ))
            .into());
        }
        if let Some(j) = scenario_json {
            self.plants[i] = Self::build(py, j, Some(self.dims))?;
        }
        let p = &mut self.plants[i];
        let v = py.detach(|| guarded(|| p.reset(seed).map(|_| state_vec(p))))?;
        Ok(PyArray1::from_vec(py, v))
    }

    /// step(u (n_plants, thrusters)) -> (states (n_plants, width), ok (n_plants,) bool): one
    /// interval of every plant that has not diverged (a diverged plant keeps its state and
    /// reports ok = False until reset).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
    ) -> BindResult<StepOut<'py>> {
        let src = u.as_slice()?;
        let (n, m) = (self.plants.len(), self.dims.1);
        if src.len() != n * m {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `u` = {} values: expected shape ({n}, {m})",
                src.len()
            ))
            .into());
        }
        let w = self.plants[0].width();
        let plants = &mut self.plants;
        let (out, ok) = py.detach(|| {
            guarded(|| {
                let mut out = vec![0.0; n * w];
                let mut ok = vec![false; n];
                for (k, p) in plants.iter_mut().enumerate() {
                    if p.status().name() == "finished" {
                        ok[k] = p.step(&src[k * m..(k + 1) * m])?;
                    }
                    p.write_state(&mut out[k * w..(k + 1) * w]);
                }
                Ok::<_, auv_core::AuvError>((out, ok))
            })
        })?;
        Ok((
            PyArray1::from_vec(py, out).reshape([n, w])?,
            PyArray1::from_vec(py, ok),
        ))
    }

    /// step_obs(actions (n_plants, thrusters), u_mid, u_half, u_scale) -> (obs float32
    /// (n_plants, 3 n_dof + thrusters), t (n_plants,), ok (n_plants,) bool): the Gymnasium
    /// step. Thrust u = u_mid + clip(action, −1, 1) u_half; obs = [e, z1, ν,
    /// u_applied / u_scale] (e with wrapped angles, z1 = η_meas − η_R).
    fn step_obs<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        u_mid: Vec<f64>,
        u_half: Vec<f64>,
        u_scale: Vec<f64>,
    ) -> BindResult<ObsOut<'py>> {
        let src = actions.as_slice()?;
        let (n, m) = (self.plants.len(), self.dims.1);
        if src.len() != n * m || u_mid.len() != m || u_half.len() != m || u_scale.len() != m {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `actions` = {} values: expected shape ({n}, {m}) and {m} values of u_mid, u_half, u_scale",
                src.len()
            ))
            .into());
        }
        let d = 3 * self.dims.0 + m;
        let w = self.plants[0].width();
        let inv: Vec<f64> = u_scale.iter().map(|x| 1.0 / x).collect();
        let plants = &mut self.plants;
        let (obs, t, ok) = py.detach(|| {
            guarded(|| {
                let mut obs = vec![0.0f32; n * d];
                let (mut t, mut ok) = (vec![0.0; n], vec![false; n]);
                let mut scratch = vec![0.0; w];
                let mut u = vec![0.0; m];
                for (k, p) in plants.iter_mut().enumerate() {
                    if p.status().name() == "finished" {
                        for j in 0..m {
                            let a = src[k * m + j];
                            let a = if a.is_nan() { a } else { a.clamp(-1.0, 1.0) };
                            u[j] = u_mid[j] + a * u_half[j];
                        }
                        ok[k] = p.step(&u)?;
                    }
                    write_obs(p, &inv, &mut scratch, &mut obs[k * d..(k + 1) * d]);
                    t[k] = p.t();
                }
                Ok::<_, auv_core::AuvError>((obs, t, ok))
            })
        })?;
        Ok((
            PyArray1::from_vec(py, obs).reshape([n, d])?,
            PyArray1::from_vec(py, t),
            PyArray1::from_vec(py, ok),
        ))
    }

    /// observe(i, u_scale) -> float32 (3 n_dof + thrusters,): plant i's observation now.
    fn observe<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        u_scale: Vec<f64>,
    ) -> BindResult<Bound<'py, PyArray1<f32>>> {
        let (n, m) = self.dims;
        let p = match self.plants.get(i) {
            Some(p) if u_scale.len() == m => p,
            _ => {
                return Err(ParameterError::new_err(format!(
                    "invalid parameter `i` = {i} or `u_scale` ({} values): expected an index below {} and {m} values",
                    u_scale.len(),
                    self.plants.len()
                ))
                .into())
            }
        };
        let inv: Vec<f64> = u_scale.iter().map(|x| 1.0 / x).collect();
        let mut scratch = vec![0.0; p.width()];
        let mut out = vec![0.0f32; 3 * n + m];
        write_obs(p, &inv, &mut scratch, &mut out);
        Ok(PyArray1::from_vec(py, out))
    }

    /// states() -> (n_plants, width): every plant's state now.
    fn states<'py>(&self, py: Python<'py>) -> BindResult<Bound<'py, PyArray2<f64>>> {
        let w = self.plants[0].width();
        let mut out = vec![0.0; self.plants.len() * w];
        for (k, p) in self.plants.iter().enumerate() {
            p.write_state(&mut out[k * w..(k + 1) * w]);
        }
        Ok(PyArray1::from_vec(py, out).reshape([self.plants.len(), w])?)
    }

    /// Status dict of plant i.
    fn status<'py>(&self, py: Python<'py>, i: usize) -> BindResult<Bound<'py, PyDict>> {
        match self.plants.get(i) {
            Some(p) => Ok(status_dict(py, p.status())?),
            None => Err(ParameterError::new_err(format!(
                "invalid parameter `i` = {i}: expected an index below {}",
                self.plants.len()
            ))
            .into()),
        }
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PlantSession>()?;
    m.add_class::<VecPlantSession>()?;
    m.add_class::<PlantCheckpoint>()?;
    Ok(())
}
