//! Verlet neighbour list for the simplified scheme (Verlet, Phys. Rev. 159 (1967) 98;
//! Allen & Tildesley, "Computer Simulation of Liquids", §5.3): every pair closer than
//! `d_p + skin` when the list is built, reused while no pair left out can have come
//! within reach of a contact.
//!
//! Validity: a pair left out was at least `d_p + skin` apart at the build. Since then
//! the pair has closed in by at most `|dr_a - dr_b| <= sqrt(R_x^2 + R_y^2)`, with `R_x`,
//! `R_y` the ranges (largest minus smallest) of the particles' displacements since the
//! build; the common motion of a falling bed drops out. The pair search rejects pairs
//! farther apart than `d_p + 2 v_max h`, so a left-out pair would have been rejected as
//! long as `sqrt(R_x^2 + R_y^2) + 2 v_max h < skin` (checked with a 10 % margin). The
//! search therefore finds exactly what a full search would, whenever the list is built.
//!
//! Order: pairs are stored as `(a, b)`, `a < b`, sorted by `a` then `b`, so the order of
//! the pairs found (which sets the order of overlap separation) depends only on the
//! particle state, not on when the list was built or with which skin; a resumed run
//! stays bit-identical.
//!
//! Skin: chosen at each build from how fast pairs closed in under the last list, so that
//! a list lasts about [`TARGET_LIFE`] sub-steps: `skin = (L c + reach) / 0.9`, with `c`
//! the closing per sub-step measured at the last rebuild, clamped to the range the
//! caller allows. A free-falling gas keeps the narrowest skin (fewest pairs per step);
//! in a moving plug, where particles raining off its back meet the next front at
//! ~5 m/s, the widest skin makes each list last about twice as long.

use crate::particles::{CellList, Container, Particles};

/// Sub-steps a list should last. Where particles rain onto a plug at ~5 m/s
/// (closing 0.05 mm per 1e-5 s sub-step), a 0.25 d_p list lasts 0.9 x 0.75 / 0.05 = 13
/// sub-steps and 25 takes the widest skin, 0.5 d_p; the free fall (~0.015 mm per
/// sub-step) stays at the narrowest. (1 s paper run at k = 20: 22.9 -> 20.2 s CPU.)
pub(crate) const TARGET_LIFE: f64 = 25.0;

/// Pairs within `d_p + skin` at the last build, and the positions of that build.
#[derive(Debug, Clone, Default)]
pub(crate) struct NeighbourList {
    /// Pairs `(a, b)`, `a < b`, in increasing order.
    pairs: Vec<(u32, u32)>,
    /// Positions at the build \[m\].
    x0: Vec<f64>,
    y0: Vec<f64>,
    /// Partners of one particle during the build.
    partners: Vec<u32>,
    built: bool,
    /// Skin of the current list \[m\].
    skin: f64,
    /// Sub-steps the current list has been checked for (`is_stale` calls since the build).
    uses: u32,
    /// Closing-in bound found by the last `is_stale` \[m\].
    closing: f64,
}

impl NeighbourList {
    /// Empty list with room for `count` particles.
    pub(crate) fn with_capacity(count: usize) -> Self {
        NeighbourList {
            pairs: Vec::with_capacity(3 * count),
            x0: Vec::with_capacity(count),
            y0: Vec::with_capacity(count),
            partners: Vec::with_capacity(16),
            built: false,
            skin: 0.0,
            uses: 0,
            closing: 0.0,
        }
    }

    /// The pairs, `a < b`, in increasing order.
    #[inline]
    pub(crate) fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Whether the list must be built again before a sub-step in which a pair can close
    /// in by `reach` \[m\] (`2 v_max h`), for the pair search to stay exact.
    pub(crate) fn is_stale(&mut self, p: &Particles, container: &Container, reach: f64) -> bool {
        let n = p.len();
        if !self.built || self.x0.len() != n {
            return true;
        }
        let [low_x, high_x, low_y, high_y] = if container.is_periodic() {
            displacement_ranges::<true>(p, &self.x0, &self.y0, container.height)
        } else {
            displacement_ranges::<false>(p, &self.x0, &self.y0, container.height)
        };
        let closing = (high_x - low_x).hypot(high_y - low_y);
        self.closing = closing;
        self.uses += 1;
        let fresh = closing + reach < 0.9 * self.skin; // false for NaN
        !fresh
    }

    /// Skin for the next build within `[narrowest, widest]` \[m\]: about
    /// [`TARGET_LIFE`] sub-steps at the closing rate of the last list (the narrowest for
    /// the first list).
    pub(crate) fn next_skin(&self, reach: f64, narrowest: f64, widest: f64) -> f64 {
        if !self.built || self.uses <= 1 {
            return narrowest;
        }
        // The last check saw `closing` after `uses - 1` sub-steps of motion.
        let rate = self.closing / f64::from(self.uses - 1);
        let skin = (TARGET_LIFE * rate + reach) / 0.9;
        if skin.is_finite() {
            skin.clamp(narrowest, widest)
        } else {
            narrowest
        }
    }

    /// Builds the list from `cells` (built from `p`): each particle's partners of higher
    /// slot within `d + skin` \[m\] in its 3 x 3 block of cells (minimum image along y).
    /// `d + skin` must not exceed `cells.range()`.
    pub(crate) fn build(
        &mut self,
        p: &Particles,
        cells: &CellList,
        container: &Container,
        d: f64,
        skin: f64,
    ) {
        debug_assert!(d + skin <= cells.range());
        let range = d + skin;
        self.skin = skin;
        self.uses = 0;
        let n = p.len();
        self.x0.clear();
        self.x0.extend_from_slice(&p.x[..n]);
        self.y0.clear();
        self.y0.extend_from_slice(&p.y[..n]);
        self.pairs.clear();
        let range_squared = range * range;
        let (x, y) = (&p.x[..n], &p.y[..n]);
        let mut neighbours = [0usize; 9];
        for a in 0..n {
            let count = cells.neighbourhood(cells.cell_of(a), &mut neighbours);
            let cells_of_a = &neighbours[..count];
            // Every member is written and only a partner kept (the index advanced by
            // the test's outcome): half the members are lower slots and many are out of
            // range, a coin toss for the branch predictor either way.
            let members: usize = cells_of_a.iter().map(|&c| cells.members(c).len()).sum();
            self.partners.resize(members, 0);
            let mut found = 0;
            for &cell in cells_of_a {
                for &b in cells.members(cell) {
                    let k = b as usize;
                    let dx = x[a] - x[k];
                    let dy = container.nearest_image(y[a] - y[k]);
                    self.partners[found] = b;
                    found += ((k > a) & (dx * dx + dy * dy < range_squared)) as usize;
                }
            }
            self.partners.truncate(found);
            self.partners.sort_unstable();
            let a = a as u32;
            self.pairs.extend(self.partners.iter().map(|&b| (a, b)));
        }
        self.built = true;
    }

    /// Forces a build before the next use.
    pub(crate) fn invalidate(&mut self) {
        self.built = false;
    }

    /// Heap bytes (capacity included).
    pub(crate) fn bytes(&self) -> usize {
        8 * (self.pairs.capacity() + self.x0.capacity() + self.y0.capacity())
            + 4 * self.partners.capacity()
    }
}

/// Smallest and largest displacement since the build along x and y (nearest image along
/// y when `PERIODIC`, pipe height `height`), each range holding 0: `[low_x, high_x,
/// low_y, high_y]` [m]. Four lanes of running minima and maxima break the chains of
/// dependent comparisons (the extremes do not depend on the order). Each keeps the
/// value it has on a NaN, as `f64::min`/`max` do, so the ranges are theirs (where the
/// two could differ, in the sign of a zero extreme, `high - low` does not).
#[inline(always)]
fn displacement_ranges<const PERIODIC: bool>(
    p: &Particles,
    x0: &[f64],
    y0: &[f64],
    height: f64,
) -> [f64; 4] {
    const LANES: usize = 4;
    let n = p.len();
    let (x, y, x0, y0) = (&p.x[..n], &p.y[..n], &x0[..n], &y0[..n]);
    let half = 0.5 * height;
    let displacement = |k: usize| {
        let dy = y[k] - y0[k];
        // Container::nearest_image, written out.
        let dy = if !PERIODIC {
            dy
        } else if dy > half {
            dy - height
        } else if dy < -half {
            dy + height
        } else {
            dy
        };
        (x[k] - x0[k], dy)
    };
    let mut lanes = [[0.0f64; LANES]; 4];
    let mut note = |lane: usize, (dx, dy): (f64, f64)| {
        let [low_x, high_x, low_y, high_y] = &mut lanes;
        low_x[lane] = if dx < low_x[lane] { dx } else { low_x[lane] };
        high_x[lane] = if dx > high_x[lane] { dx } else { high_x[lane] };
        low_y[lane] = if dy < low_y[lane] { dy } else { low_y[lane] };
        high_y[lane] = if dy > high_y[lane] { dy } else { high_y[lane] };
    };
    let whole = n / LANES * LANES;
    for start in (0..whole).step_by(LANES) {
        for lane in 0..LANES {
            note(lane, displacement(start + lane));
        }
    }
    for k in whole..n {
        note(0, displacement(k));
    }
    let fold =
        |v: &[f64; LANES], pick: fn(f64, f64) -> f64| pick(pick(v[0], v[1]), pick(v[2], v[3]));
    [
        fold(&lanes[0], f64::min),
        fold(&lanes[1], f64::max),
        fold(&lanes[2], f64::min),
        fold(&lanes[3], f64::max),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Axial, Random};

    fn random_gas(count: usize, container: &Container, seed: u64) -> Particles {
        let mut random = Random::new(seed);
        let mut p = Particles::default();
        for _ in 0..count {
            let x = random.uniform(0.0015, container.width - 0.0015);
            let y = random.uniform(0.0, container.height);
            p.push(x, y, 0.0, 0.0);
        }
        p
    }

    #[test]
    fn a_list_of_any_skin_holds_exactly_the_pairs_within_d_plus_skin() {
        // Cells 1.5 d wide (the widest skin): for skins 0.25 d and 0.5 d the list must be
        // the brute-force pairs within d + skin (minimum image), in (a, b) order.
        let d = 0.003;
        for axial in [Axial::Periodic, Axial::Closed] {
            let container = Container {
                width: 0.06,
                height: 0.045,
                axial,
            };
            let p = random_gas(400, &container, 11);
            let mut cells = CellList::new(&container, 1.5 * d, p.len());
            cells.build(&p);
            for skin in [0.25 * d, 0.5 * d] {
                let mut list = NeighbourList::with_capacity(p.len());
                list.build(&p, &cells, &container, d, skin);
                let mut expected = Vec::new();
                for a in 0..p.len() {
                    for b in a + 1..p.len() {
                        let dy = container.nearest_image(p.y[a] - p.y[b]);
                        if (p.x[a] - p.x[b]).powi(2) + dy * dy < (d + skin).powi(2) {
                            expected.push((a as u32, b as u32));
                        }
                    }
                }
                assert!(expected.len() > 100, "{axial:?}: {}", expected.len());
                assert_eq!(list.pairs(), &expected[..], "{axial:?}, skin {skin}");
            }
        }
    }

    #[test]
    fn the_skin_follows_the_closing_rate_within_its_bounds() {
        // Every particle moved by +-delta along x after 4 sub-steps: the closing bound is
        // 2 delta, so 2 delta / 4 per sub-step, and the next skin is
        // (TARGET_LIFE * delta / 2 + reach) / 0.9, clamped to [narrowest, widest]: the
        // narrowest, one between, the widest.
        let d = 0.003;
        let container = Container {
            width: 0.06,
            height: 0.045,
            axial: Axial::Periodic,
        };
        let mut p = random_gas(200, &container, 5);
        let mut cells = CellList::new(&container, 1.5 * d, p.len());
        cells.build(&p);
        let mut list = NeighbourList::with_capacity(p.len());
        let (narrowest, widest, reach) = (0.25 * d, 0.5 * d, 1e-6);
        assert_eq!(list.next_skin(reach, narrowest, widest), narrowest);
        list.build(&p, &cells, &container, d, narrowest);
        for delta in [1e-6, 1e-4, 2e-4] {
            list.build(&p, &cells, &container, d, narrowest);
            let mut moved = p.clone();
            for k in 0..moved.len() {
                moved.x[k] += if k % 2 == 0 { delta } else { -delta };
            }
            for _ in 0..4 {
                list.is_stale(&p, &container, reach);
            }
            list.is_stale(&moved, &container, reach);
            let expected = (TARGET_LIFE * 2.0 * delta / 4.0 + reach) / 0.9;
            let skin = list.next_skin(reach, narrowest, widest);
            let expected = expected.clamp(narrowest, widest);
            assert!(
                (skin - expected).abs() < 1e-9 * expected,
                "delta {delta}: {skin} vs {expected}"
            );
        }
        p.x[0] += 1e-3;
        assert!(
            list.is_stale(&p, &container, reach),
            "moved beyond the skin"
        );
    }
}
