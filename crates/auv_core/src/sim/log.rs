//! The closed and open loops' logs: named columns, preallocated once for the whole run.

use crate::error::{AuvError, Result};

/// Named columnar time series, preallocated for the whole run.
#[derive(Clone, Debug, Default)]
pub struct Log {
    /// (name, width, row-major data of `len` rows × width).
    pub columns: Vec<(&'static str, usize, Vec<f64>)>,
    /// Rows written.
    pub len: usize,
}

/// The ways out of a log too large for memory, for the error message.
pub const LOG_HINT: &str = "pass log=False (summary metrics only), keep one row in N with \
     log_every=N, or shorten t_final";

impl Log {
    /// Bytes of a log of `rows` rows with these columns.
    pub fn bytes(spec: &[(&'static str, usize)], rows: usize) -> u128 {
        let width: usize = spec.iter().map(|c| c.1).sum();
        crate::memory::bytes(rows as u128, 8 * width as u128)
    }

    /// A log with room for `rows` rows, sized first: [`AuvError::OutOfMemory`] if it does not
    /// fit (see [`crate::memory`]), never an abort.
    pub(crate) fn new(spec: &[(&'static str, usize)], rows: usize) -> Result<Self> {
        let b = Self::bytes(spec, rows);
        let what = format!("a log of {rows} rows");
        crate::memory::check(&what, b, LOG_HINT)?;
        let mut columns = Vec::with_capacity(spec.len());
        for (n, w) in spec {
            let mut v = Vec::new();
            v.try_reserve_exact(rows.saturating_mul(*w))
                .map_err(|e| AuvError::OutOfMemory {
                    what: what.clone(),
                    bytes: b,
                    limit: format!("the allocation failed ({e})"),
                    hint: LOG_HINT.into(),
                })?;
            columns.push((*n, *w, v));
        }
        Ok(Log { columns, len: 0 })
    }
    #[inline]
    pub(crate) fn put(&mut self, col: usize, x: &[f64]) {
        debug_assert!(
            x.len() <= self.columns[col].1,
            "column {}",
            self.columns[col].0
        );
        self.columns[col].2.extend_from_slice(x);
    }
    /// The data of a column by name.
    pub fn get(&self, name: &str) -> Option<(usize, &[f64])> {
        self.columns
            .iter()
            .find(|c| c.0 == name)
            .map(|c| (c.1, c.2.as_slice()))
    }
}

/// Columns of the closed-loop log.
pub fn closed_loop_columns(n: usize, m: usize) -> Vec<(&'static str, usize)> {
    vec![
        ("t", 1),
        ("eta", n),
        ("nu", n),
        ("eta_d", n),
        ("eta_d_adj", n),
        ("eta_R", n),
        ("z1", n),
        ("z2", n),
        ("alpha", n),
        ("alpha_dot", n),
        ("u_cmd", m),
        ("u", m),
        ("u_applied", m),
        ("tau", n),
        ("rho_hat", 4 * n),
        ("K", m),
        ("current", 3),
        ("phi", 1),
        ("clip_acted", 1),
        ("e", n),
        ("tau_demand", n),
        ("unattainable", n),
        ("degraded", 1),
        ("k_hat", m),
        ("stuck_hat", m),
        ("eta_hat", n),
        ("nu_hat", n),
        ("nav_error", 2 * n),
        ("nav_std", 2 * n),
        ("sensor_health", crate::sensing::N_SENSORS),
        ("z1_true", n),
        ("thrust_scale_hat", 1),
        ("current_hat", 3),
    ]
}

/// Columns of the open-loop log.
pub fn open_loop_columns(n: usize, m: usize) -> Vec<(&'static str, usize)> {
    vec![
        ("t", 1),
        ("eta", n),
        ("nu", n),
        ("tau", n),
        ("u_cmd", m),
        ("u_applied", m),
        ("K", m),
        ("current", 3),
    ]
}
