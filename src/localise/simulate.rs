//! Seeded test routes for an area in the golden layout: random walks along
//! successors with no revisits (so no reversal), never entering a
//! highway-flagged location, all distinct. Written as `test_routes.csv` and
//! `test_turns_{30,45,60}.csv`, exactly like the authors' files.

use std::collections::HashSet;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::store::{StoreError, write_atomic};

use super::golden::{AreaGraph, Routes, TurnBits, compute_turns};

/// Errors of route simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The graph cannot hold that many distinct routes of that length.
    #[error(
        "only {found} distinct routes of {len} locations found after {tries} walks (wanted {wanted}); use shorter or fewer routes, or a larger area"
    )]
    TooFew {
        /// Routes found.
        found: usize,
        /// Routes wanted.
        wanted: usize,
        /// Locations per route.
        len: usize,
        /// Walks tried.
        tries: usize,
    },
    /// Writing failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Draws `count` distinct routes of `len` locations with seed `seed`.
pub fn simulate_routes(
    graph: &AreaGraph,
    count: usize,
    len: usize,
    seed: u64,
) -> Result<Routes, SimulateError> {
    let starts: Vec<u32> = (0..graph.len() as u32)
        .filter(|&v| !graph.locations[v as usize].highway)
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut seen = HashSet::new();
    let mut routes = Vec::with_capacity(count);
    let max_tries = 1000 * count.max(1);
    let mut tries = 0;
    let mut options = Vec::new();
    while routes.len() < count && tries < max_tries && !starts.is_empty() {
        tries += 1;
        let mut walk = vec![starts[rng.random_range(0..starts.len())]];
        while walk.len() < len {
            let last = *walk.last().expect("non-empty");
            options.clear();
            options.extend(
                graph
                    .successors(last)
                    .iter()
                    .copied()
                    .filter(|&s| !graph.locations[s as usize].highway && !walk.contains(&s)),
            );
            if options.is_empty() {
                break;
            }
            walk.push(options[rng.random_range(0..options.len())]);
        }
        if walk.len() == len && seen.insert(walk.clone()) {
            routes.push(walk);
        }
    }
    if routes.len() < count {
        return Err(SimulateError::TooFew {
            found: routes.len(),
            wanted: count,
            len,
            tries,
        });
    }
    Ok(Routes { routes })
}

/// Writes `test_routes.csv` and `test_turns_{30,45,60}.csv` into `dir`.
pub fn write_routes(dir: &Path, graph: &AreaGraph, routes: &Routes) -> Result<(), StoreError> {
    write_atomic(&dir.join("test_routes.csv"), |w| {
        writeln!(w, "route_id,step,index")?;
        for (r, route) in routes.routes.iter().enumerate() {
            for (s, v) in route.iter().enumerate() {
                writeln!(w, "{r},{s},{v}")?;
            }
        }
        Ok(())
    })?;
    for t in [30, 45, 60] {
        let bits: TurnBits = compute_turns(graph, routes, t);
        write_atomic(&dir.join(format!("test_turns_{t}.csv")), |w| {
            writeln!(w, "route_id,step,turn")?;
            for (r, b) in bits.bits.iter().enumerate() {
                for (s, &bit) in b.iter().enumerate() {
                    writeln!(w, "{r},{},{}", s + 1, u8::from(bit))?;
                }
            }
            Ok(())
        })?;
    }
    Ok(())
}
