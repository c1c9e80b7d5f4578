//! The path language that addresses fields of the scenario's JSON form (`faults[0].onset`,
//! `eta0[2]`, `faults[*].onset`), and writing a value there.

use crate::error::{AuvError, Result};
use serde_json::Value;

#[derive(Clone, Debug, PartialEq)]
pub(super) enum Seg {
    Key(String),
    Index(usize),
    All,
}

pub(super) fn parse_path(p: &str) -> Result<Vec<Seg>> {
    let bad = |why: &str| {
        AuvError::invalid(
            "dispersion path",
            format!("{p:?}"),
            format!("a path like `faults[0].onset`, `eta0[2]` or `faults[*].onset` ({why})"),
        )
    };
    let mut segs = Vec::new();
    let b = p.as_bytes();
    let mut i = 0;
    let ident = |i: &mut usize| -> String {
        let s = *i;
        while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == b'_') {
            *i += 1;
        }
        p[s..*i].to_string()
    };
    let first = ident(&mut i);
    if first.is_empty() {
        return Err(bad("it must start with a field name"));
    }
    segs.push(Seg::Key(first));
    while i < b.len() {
        match b[i] {
            b'.' => {
                i += 1;
                let k = ident(&mut i);
                if k.is_empty() {
                    return Err(bad("a field name must follow `.`"));
                }
                segs.push(Seg::Key(k));
            }
            b'[' => {
                let close = p[i..]
                    .find(']')
                    .map(|c| c + i)
                    .ok_or_else(|| bad("unclosed `[`"))?;
                let inner = p[i + 1..close].trim();
                if inner == "*" {
                    segs.push(Seg::All);
                } else {
                    let n: usize = inner
                        .parse()
                        .map_err(|_| bad("an index is a non-negative integer or `*`"))?;
                    segs.push(Seg::Index(n));
                }
                i = close + 1;
            }
            _ => return Err(bad("unexpected character")),
        }
    }
    Ok(segs)
}

fn seg_text(segs: &[Seg]) -> String {
    let mut s = String::new();
    for (k, g) in segs.iter().enumerate() {
        match g {
            Seg::Key(name) if k == 0 => s.push_str(name),
            Seg::Key(name) => {
                s.push('.');
                s.push_str(name);
            }
            Seg::Index(n) => s.push_str(&format!("[{n}]")),
            Seg::All => s.push_str("[*]"),
        }
    }
    s
}

/// Write `new` at `segs` inside `v`; returns how many places were written. Below a `[*]`,
/// elements that lack the rest of the path are skipped; elsewhere a missing step is an error.
pub(super) fn set_at(
    v: &mut Value,
    segs: &[Seg],
    done: usize,
    all: &[Seg],
    new: &Value,
    wild: bool,
) -> std::result::Result<usize, String> {
    let Some(seg) = segs.first() else {
        *v = new.clone();
        return Ok(1);
    };
    let here = || {
        if done == 0 {
            "the scenario".to_string()
        } else {
            format!("`{}`", seg_text(&all[..done]))
        }
    };
    match seg {
        Seg::Key(k) => match v {
            Value::Object(map) => match map.get_mut(k) {
                Some(child) => set_at(child, &segs[1..], done + 1, all, new, wild),
                None if wild => Ok(0),
                None => {
                    let mut keys: Vec<&String> = map.keys().collect();
                    keys.sort();
                    Err(format!(
                        "{} has no field `{k}` (fields: {})",
                        here(),
                        keys.iter()
                            .map(|s| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                }
            },
            _ if wild => Ok(0),
            _ => Err(format!(
                "{} is not a table, so it has no field `{k}`",
                here()
            )),
        },
        Seg::Index(n) => match v {
            Value::Array(a) if *n < a.len() => {
                set_at(&mut a[*n], &segs[1..], done + 1, all, new, wild)
            }
            _ if wild => Ok(0),
            Value::Array(a) => Err(format!(
                "{} has {} elements, so it has no index {n}",
                here(),
                a.len()
            )),
            _ => Err(format!("{} is not a list, so it has no index {n}", here())),
        },
        Seg::All => match v {
            Value::Array(a) => {
                let mut count = 0;
                for x in a.iter_mut() {
                    count += set_at(x, &segs[1..], done + 1, all, new, true)?;
                }
                if count == 0 && !wild {
                    return Err(format!(
                        "no element of {} has `{}`",
                        here(),
                        seg_text(&segs[1..]).trim_start_matches('.')
                    ));
                }
                Ok(count)
            }
            _ if wild => Ok(0),
            _ => Err(format!(
                "{} is not a list, so `[*]` selects nothing",
                here()
            )),
        },
    }
}
