//! The registered problems: one file each; adding a problem is adding its file and one line
//! to [`REGISTRY`].

use crate::Method;
use crate::run::{RunError, SolveOptions};

// ANCHOR: modules
pub mod block_move;
pub mod brachistochrone;
pub mod bryson_denham;
pub mod cart_pole;
pub mod glider;
pub mod goddard;
pub mod lifting;
pub mod min_time;
pub mod sliding_mass;
pub mod van_der_pol;
// ANCHOR_END: modules

// ANCHOR: entry
/// A problem the command line can solve.
pub struct Entry {
    pub name: &'static str,
    pub summary: &'static str,
    pub method: Method,
    pub intervals: usize,
    pub run: fn(&SolveOptions) -> Result<crate::run::Run, RunError>,
}
// ANCHOR_END: entry

// ANCHOR: registry
pub const REGISTRY: &[Entry] = &[
    block_move::ENTRY,
    brachistochrone::ENTRY,
    min_time::ENTRY,
    goddard::ENTRY,
    glider::ENTRY,
    cart_pole::ENTRY,
    bryson_denham::ENTRY,
    sliding_mass::ENTRY,
    van_der_pol::ENTRY,
    lifting::ENTRY,
];
// ANCHOR_END: registry

/// A named formulation of a problem, chosen with `--variant NAME`.
pub struct Variant {
    pub name: &'static str,
    pub summary: &'static str,
    /// Whether `--method` and `--intervals` apply (a collocation mesh).
    pub mesh: bool,
}

/// The variants a problem offers, its default first; empty for a problem with one
/// formulation.
pub fn variants(problem: &str) -> &'static [Variant] {
    match problem {
        "lifting" => lifting::VARIANTS,
        _ => &[],
    }
}

/// The variant `requested` of `problem` (the default when none): an error listing the
/// variants when there is no such one.
pub fn check_variant(
    problem: &str,
    variants: &'static [Variant],
    requested: Option<&str>,
) -> Result<&'static str, RunError> {
    let Some(v) = requested else {
        return Ok(variants.first().map_or("", |d| d.name));
    };
    match variants.iter().find(|d| d.name == v) {
        Some(d) => Ok(d.name),
        None => {
            let list: Vec<String> = variants
                .iter()
                .map(|d| format!("'{}' ({})", d.name, d.summary))
                .collect();
            Err(RunError::Option(format!(
                "problem '{problem}' has no variant '{v}'; its variants are {}",
                list.join(", ")
            )))
        }
    }
}

/// Looks a problem up by name.
pub fn find(name: &str) -> Result<&'static Entry, RunError> {
    REGISTRY
        .iter()
        .find(|e| e.name == name)
        .ok_or_else(|| RunError::UnknownProblem(name.to_string()))
}
