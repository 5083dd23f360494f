//! The paper's simplified hard-sphere scheme (Ouyang & Li 1999, as SPEC §2 recalls it):
//! every approaching pair and particle-wall pair that touches during the step is a
//! candidate; candidates are resolved in order of contact time, and a particle that has
//! collided is skipped for the rest of the step.

use super::rule;
use super::stepper::{Acceleration, ParticleStepper, StepStats, USED, WALL};
use crate::particles::Particles;

/// A contact predicted for the step: time into the sub-step, particle, partner (a
/// particle slot or `WALL + wall`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    time: f64,
    a: u32,
    b: u32,
}

impl ParticleStepper {
    /// One collision sub-step of the simplified scheme; returns the largest overlap at
    /// its start / d_p.
    pub(super) fn simplified(
        &mut self,
        p: &mut Particles,
        acceleration: Acceleration<'_>,
        h: f64,
        start: f64,
        stats: &mut StepStats,
    ) -> f64 {
        let overlap = self.find_candidates(p, acceleration, h);
        let mut candidates = std::mem::take(&mut self.candidates);
        candidates.sort_unstable_by(|l, r| {
            l.time.total_cmp(&r.time).then(l.a.cmp(&r.a)).then(l.b.cmp(&r.b))
        });
        for c in &candidates {
            let a = c.a as usize;
            if self.flags[a] & USED != 0 {
                continue;
            }
            let time = start + c.time;
            if c.b >= WALL {
                if self.resolve_wall(p, acceleration, a, c.b - WALL, c.time, time) {
                    self.flags[a] |= USED;
                    stats.wall_collisions += 1;
                }
            } else {
                let b = c.b as usize;
                if self.flags[b] & USED == 0 && self.resolve_pair(p, acceleration, a, b, c.time, time) {
                    self.flags[a] |= USED;
                    self.flags[b] |= USED;
                    stats.pair_collisions += 1;
                }
            }
        }
        self.candidates = candidates;
        overlap
    }

    /// Fills `self.candidates` with the contacts of the sub-step (from the state at its
    /// start; relative motion of a pair taken as linear). Returns the largest overlap /
    /// d_p. Pair loop over each cell's 3 x 3 neighbourhood, each pair once (`b > a`).
    fn find_candidates(&mut self, p: &Particles, acceleration: Acceleration<'_>, h: f64) -> f64 {
        let d = self.properties.diameter;
        let mut candidates = std::mem::take(&mut self.candidates);
        candidates.clear();
        let mut min_distance_squared = f64::INFINITY;
        let mut min_wall_gap = f64::INFINITY;
        let mut neighbours = [0usize; 9];
        for cell in 0..self.cells.cell_count() {
            let count = self.cells.neighbourhood(cell, &mut neighbours);
            for &a in self.cells.members(cell) {
                let a = a as usize;
                self.for_each_wall(p, acceleration, a, 0.0, |wall, gap, slope, half| {
                    min_wall_gap = min_wall_gap.min(gap);
                    if let Some(u) = rule::wall_contact_time(gap, slope, half, h) {
                        candidates.push(Candidate { time: u, a: a as u32, b: WALL + wall });
                    }
                });
                let (xa, ya, vxa, vya) = (p.x[a], p.y[a], p.vx[a], p.vy[a]);
                for &cell_b in &neighbours[..count] {
                    for &b in self.cells.members(cell_b) {
                        if (b as usize) <= a {
                            continue;
                        }
                        let b = b as usize;
                        let r = (xa - p.x[b], self.container.nearest_image(ya - p.y[b]));
                        min_distance_squared = min_distance_squared.min(r.0 * r.0 + r.1 * r.1);
                        let w = (vxa - p.vx[b], vya - p.vy[b]);
                        if let Some(u) = rule::pair_contact_time(r, w, d, h) {
                            candidates.push(Candidate { time: u, a: a as u32, b: b as u32 });
                        }
                    }
                }
            }
        }
        self.candidates = candidates;
        overlap_fraction(min_distance_squared, min_wall_gap, d)
    }
}

/// Largest overlap / d_p from the smallest centre distance squared and wall gap.
pub(super) fn overlap_fraction(min_distance_squared: f64, min_wall_gap: f64, d: f64) -> f64 {
    let pair = if min_distance_squared < d * d {
        d - min_distance_squared.sqrt()
    } else {
        0.0
    };
    pair.max(-min_wall_gap).max(0.0) / d
}
