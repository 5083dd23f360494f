//! The suspension kick and pass 1 of the pair search (the screen), one after the
//! other over the whole load, or together chunk by chunk of the neighbour list
//! ([`ScreenPlan`]) so that the spheres a chunk reads are screened while the kick has
//! just left them in cache. Both ways give the same numbers to the bit.

use super::super::geometry::Pipe3;
use super::super::particles::Spheres;
use super::{axial_contacts, pair_contact, separation, Candidate, Forcing3};
use crate::parallel::Threads;
use std::ops::Range;

/// A sphere's position and velocity `[x, y, z, v_x, v_y, v_z]`, one cache line.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(super) struct Packed(pub(super) [f64; 6]);

/// The spheres' positions and velocities into `packed`, slot by slot (block by block
/// of [`BLOCK`] on `threads`).
pub(super) fn pack(threads: &Threads, s: &Spheres, packed: &mut Vec<Packed>) {
    let n = s.len();
    packed.resize(n, Packed::default());
    let tasks: Vec<(usize, &mut [Packed])> = (packed.chunks_mut(BLOCK).enumerate())
        .map(|(b, lines)| (b * BLOCK, lines))
        .collect();
    threads.for_each(tasks, |(first, lines)| {
        let r = first..first + lines.len();
        let (x, y, z) = (&s.x[r.clone()], &s.y[r.clone()], &s.z[r.clone()]);
        let (vx, vy, vz) = (&s.vx[r.clone()], &s.vy[r.clone()], &s.vz[r]);
        for (k, p) in lines.iter_mut().enumerate() {
            p.0 = [x[k], y[k], z[k], vx[k], vy[k], vz[k]];
        }
    });
}

/// What pass 1 of the pair search keeps: the pairs that overlap, or approach and may
/// touch within `h` (`|r + w t|^2 - d^2 >= c + 2 (r.w) t`, so no contact by `h` unless
/// `c + 2 (r.w) h < 0` and `r.w < 0`).
#[derive(Debug, Clone, Copy)]
pub(super) struct Screen<'a> {
    pub pipe: &'a Pipe3,
    pub packed: &'a [Packed],
    /// `d_p^2` \[m^2\].
    pub d2: f64,
    /// The horizon \[s\].
    pub h: f64,
}

impl Screen<'_> {
    /// Pass 1 over `pairs`, the list's pairs from index `first` on: their indices in
    /// the list into `near` from `near[count]` on; returns the new count. `PERIODIC`
    /// takes the nearest image along the axis (a loop of its own, so that the other
    /// has no test of the pipe in it).
    #[inline(never)]
    pub(super) fn pairs<const PERIODIC: bool>(
        self,
        pairs: &[(u32, u32)],
        first: usize,
        near: &mut [u32],
        count: usize,
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        {
            self.two_at_a_time::<PERIODIC>(pairs, first, near, count)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.one_at_a_time::<PERIODIC>(pairs, first, 0, near, count)
        }
    }

    /// Whether a pair passes ([`gap_and_approach`] then the test of [`Self::pairs`]).
    #[inline(always)]
    pub(super) fn keeps<const PERIODIC: bool>(self, a: u32, b: u32) -> bool {
        let (packed, d2, h) = (self.packed, self.d2, self.h);
        let (c, rw) =
            gap_and_approach::<PERIODIC>(self.pipe, &packed[a as usize], &packed[b as usize], d2);
        let may_touch = (c + 2.0 * rw * h < 0.0) & (rw < 0.0);
        may_touch | (c < 0.0)
    }

    /// [`Self::pairs`] pair by pair from `pairs[skip]` on.
    #[inline(always)]
    fn one_at_a_time<const PERIODIC: bool>(
        self,
        pairs: &[(u32, u32)],
        first: usize,
        skip: usize,
        near: &mut [u32],
        mut count: usize,
    ) -> usize {
        let near = &mut near[..count + (pairs.len() - skip)];
        for (i, &(a, b)) in pairs.iter().enumerate().skip(skip) {
            near[count] = (first + i) as u32;
            count += self.keeps::<PERIODIC>(a, b) as usize;
        }
        count
    }

    /// [`Self::pairs`] with SSE2 two pairs at a time, one in each lane: the same operations as
    /// [`gap_and_approach`] in the same order, so the same pairs to the bit
    /// (`the_two_lane_screen_finds_the_same_pairs`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn two_at_a_time<const PERIODIC: bool>(
        self,
        pairs: &[(u32, u32)],
        first: usize,
        near: &mut [u32],
        mut count: usize,
    ) -> usize {
        use std::arch::x86_64::*;
        let (pipe, packed, d2, h) = (self.pipe, self.packed, self.d2, self.h);
        let near = &mut near[..count + pairs.len()];
        let twos = pairs.len() / 2;
        // SAFETY: SSE2 is in the x86-64 baseline; every load reads 16 bytes within the 48
        // of a `[f64; 6]` found by a checked index (unaligned loads).
        unsafe {
            let (half, height) = (_mm_set1_pd(0.5 * pipe.height), _mm_set1_pd(pipe.height));
            let minus_half = _mm_set1_pd(-0.5 * pipe.height);
            let (d2v, hv, two, zero) = (
                _mm_set1_pd(d2),
                _mm_set1_pd(h),
                _mm_set1_pd(2.0),
                _mm_setzero_pd(),
            );
            let load = |p: &[f64; 6], at: usize| _mm_loadu_pd(p[at..at + 2].as_ptr());
            // Lanes (first pair, second pair) of the six components of spheres p and q.
            let lanes = |p: &[f64; 6], q: &[f64; 6]| {
                let (p0, q0) = (load(p, 0), load(q, 0));
                let (p2, q2) = (load(p, 2), load(q, 2));
                let (p4, q4) = (load(p, 4), load(q, 4));
                [
                    _mm_unpacklo_pd(p0, q0),
                    _mm_unpackhi_pd(p0, q0),
                    _mm_unpacklo_pd(p2, q2),
                    _mm_unpackhi_pd(p2, q2),
                    _mm_unpacklo_pd(p4, q4),
                    _mm_unpackhi_pd(p4, q4),
                ]
            };
            for t in 0..twos {
                let ((a0, b0), (a1, b1)) = (pairs[2 * t], pairs[2 * t + 1]);
                let a = lanes(&packed[a0 as usize].0, &packed[a1 as usize].0);
                let b = lanes(&packed[b0 as usize].0, &packed[b1 as usize].0);
                let dx = _mm_sub_pd(a[0], b[0]);
                let mut dy = _mm_sub_pd(a[1], b[1]);
                if PERIODIC {
                    dy = _mm_add_pd(dy, _mm_and_pd(_mm_cmplt_pd(dy, minus_half), height));
                    dy = _mm_sub_pd(dy, _mm_and_pd(_mm_cmpgt_pd(dy, half), height));
                }
                let dz = _mm_sub_pd(a[2], b[2]);
                let (wx, wy, wz) = (
                    _mm_sub_pd(a[3], b[3]),
                    _mm_sub_pd(a[4], b[4]),
                    _mm_sub_pd(a[5], b[5]),
                );
                let square = |v: __m128d| _mm_mul_pd(v, v);
                let r2 = _mm_add_pd(_mm_add_pd(square(dx), square(dy)), square(dz));
                let c = _mm_sub_pd(r2, d2v);
                let rw = _mm_add_pd(
                    _mm_add_pd(_mm_mul_pd(dx, wx), _mm_mul_pd(dy, wy)),
                    _mm_mul_pd(dz, wz),
                );
                let bound = _mm_add_pd(c, _mm_mul_pd(_mm_mul_pd(two, rw), hv));
                let may_touch = _mm_and_pd(_mm_cmplt_pd(bound, zero), _mm_cmplt_pd(rw, zero));
                let keep = _mm_movemask_pd(_mm_or_pd(may_touch, _mm_cmplt_pd(c, zero)));
                near[count] = (first + 2 * t) as u32;
                count += (keep & 1) as usize;
                near[count] = (first + 2 * t + 1) as u32;
                count += (keep >> 1) as usize;
            }
        }
        self.one_at_a_time::<PERIODIC>(pairs, first, 2 * twos, near, count)
    }
}

/// `(|r|^2 - d^2, r.w)` of a pair, `r = r_a - r_b` (the nearest image along a periodic
/// axis), `w = v_a - v_b`: the sums in the order `(x + y) + z`.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
pub(super) fn gap_and_approach<const PERIODIC: bool>(
    pipe: &Pipe3,
    a: &Packed,
    b: &Packed,
    d2: f64,
) -> (f64, f64) {
    let (pa, pb) = (&a.0, &b.0);
    let (height, half) = (pipe.height, 0.5 * pipe.height);
    let mut dy = pa[1] - pb[1];
    if PERIODIC {
        dy += if dy < -half { height } else { 0.0 };
        dy -= if dy > half { height } else { 0.0 };
    }
    let r = [pa[0] - pb[0], dy, pa[2] - pb[2]];
    let w = [pa[3] - pb[3], pa[4] - pb[4], pa[5] - pb[5]];
    let c = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - d2;
    (c, r[0] * w[0] + r[1] * w[1] + r[2] * w[2])
}

/// [`gap_and_approach`] with SSE2 (every x86-64 processor has it): the packed line as
/// three pairs `(x, y), (z, v_x), (v_y, v_z)`; each operation is the scalar one's, in
/// the same order, so the result is the same to the bit (`screen_is_the_scalar_one`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn gap_and_approach<const PERIODIC: bool>(
    pipe: &Pipe3,
    a: &Packed,
    b: &Packed,
    d2: f64,
) -> (f64, f64) {
    use std::arch::x86_64::*;
    let (pa, pb) = (&a.0, &b.0);
    // SAFETY: SSE2 is in the x86-64 baseline; the loads read 16 bytes within the
    // 48 of each `[f64; 6]` (unaligned loads, no alignment assumed).
    unsafe {
        let load = |p: &[f64; 6], at: usize| _mm_loadu_pd(p[at..at + 2].as_ptr());
        let mut d0 = _mm_sub_pd(load(pa, 0), load(pb, 0)); // (dx, dy)
        let d1 = _mm_sub_pd(load(pa, 2), load(pb, 2)); // (dz, wx)
        let d2v = _mm_sub_pd(load(pa, 4), load(pb, 4)); // (wy, wz)
        if PERIODIC {
            // dy += H where dy < -H/2; dy -= H where dy > H/2 (lane 1 only).
            let half = 0.5 * pipe.height;
            let height = _mm_set_pd(pipe.height, 0.0);
            let below = _mm_cmplt_pd(d0, _mm_set_pd(-half, f64::NEG_INFINITY));
            d0 = _mm_add_pd(d0, _mm_and_pd(below, height));
            let above = _mm_cmpgt_pd(d0, _mm_set_pd(half, f64::INFINITY));
            d0 = _mm_sub_pd(d0, _mm_and_pd(above, height));
        }
        let squares = _mm_mul_pd(d0, d0); // (dx^2, dy^2)
        let w01 = _mm_shuffle_pd::<0b01>(d1, d2v); // (wx, wy)
        let products = _mm_mul_pd(d0, w01); // (dx wx, dy wy)
        let high = |v: __m128d| _mm_cvtsd_f64(_mm_unpackhi_pd(v, v));
        let (dz, wz) = (_mm_cvtsd_f64(d1), high(d2v));
        let c = _mm_cvtsd_f64(squares) + high(squares) + dz * dz - d2;
        let rw = _mm_cvtsd_f64(products) + high(products) + dz * wz;
        (c, rw)
    }
}

/// `v += a dt` for every sphere; returns the largest `|v|_1` after it and the largest
/// `|v - u|_1` \[m/s\] ([`Kick::slots`]). In the same pass each sphere's position and
/// new velocity are packed for the pair screen.
pub(super) fn kick(
    threads: &Threads,
    s: &mut Spheres,
    forcing: Forcing3<'_>,
    dt: f64,
    mean: &mut [f64; 3],
    packed: &mut Vec<Packed>,
) -> (f64, f64) {
    Kick::new(forcing, dt, s.len(), mean).blocks(threads, s, packed)
}

/// The suspension kick `v += a dt` of a step: the same `a dt` for every sphere or one
/// per sphere.
#[derive(Debug, Clone, Copy)]
pub(super) struct Kick<'a> {
    uniform: [f64; 3],
    per_particle: Option<(&'a [f64], &'a [f64], &'a [f64])>,
    dt: f64,
    /// The spheres' common motion: the mean velocity of the last drift plus the mean
    /// kick \[m/s\].
    u: [f64; 3],
}

impl<'a> Kick<'a> {
    /// The kick of `forcing` over `dt` for `n` spheres; `mean`, the mean velocity of
    /// the last drift, becomes the common motion after it.
    ///
    /// Panics if a per-particle forcing does not have one entry per sphere.
    pub(super) fn new(forcing: Forcing3<'a>, dt: f64, n: usize, mean: &mut [f64; 3]) -> Self {
        let (uniform, per_particle) = match forcing {
            Forcing3::Uniform(a) => ([a[0] * dt, a[1] * dt, a[2] * dt], None),
            Forcing3::PerParticle { ax, ay, az } => {
                assert!(
                    ax.len() == n && ay.len() == n && az.len() == n,
                    "one acceleration per sphere"
                );
                let mean_of = |a: &[f64]| a.iter().sum::<f64>() / n.max(1) as f64 * dt;
                (
                    [mean_of(ax), mean_of(ay), mean_of(az)],
                    Some((&ax[..n], &ay[..n], &az[..n])),
                )
            }
        };
        let u = [
            mean[0] + uniform[0],
            mean[1] + uniform[1],
            mean[2] + uniform[2],
        ];
        *mean = u;
        Kick {
            uniform,
            per_particle,
            dt,
            u,
        }
    }

    /// `v += a dt` for the slots in `range`, each sphere's position and new velocity
    /// packed into `packed` (one line a slot of the range); returns the largest
    /// `|v_x| + |v_y| + |v_z|` after it and the largest `|v - u|` (1-norm) \[m/s\]: the
    /// spheres' common motion `u` (a fall of the whole load) is not counted. Each
    /// sphere's kick is its own and the largest values do not depend on the order, so
    /// the slots may be kicked range by range in any order, or side by side.
    #[inline]
    pub(super) fn slots(
        self,
        s: &mut Spheres,
        range: Range<usize>,
        packed: &mut [Packed],
    ) -> (f64, f64) {
        let r = range;
        self.block(KickBlock {
            first: r.start,
            x: &s.x[r.clone()],
            y: &s.y[r.clone()],
            z: &s.z[r.clone()],
            vx: &mut s.vx[r.clone()],
            vy: &mut s.vy[r.clone()],
            vz: &mut s.vz[r.clone()],
            packed: &mut packed[..r.len()],
        })
    }

    /// [`Self::slots`] of one block of slots.
    #[inline]
    fn block(self, b: KickBlock<'_>) -> (f64, f64) {
        let (u, dt, uniform) = (self.u, self.dt, self.uniform);
        let n = b.x.len();
        let r = b.first..b.first + n;
        let per_particle = self
            .per_particle
            .map(|(ax, ay, az)| (&ax[r.clone()], &ay[r.clone()], &az[r.clone()]));
        let (x, y, z) = (b.x, b.y, b.z);
        let (vx, vy, vz) = (&mut b.vx[..n], &mut b.vy[..n], &mut b.vz[..n]);
        let packed = &mut b.packed[..n];
        let (mut fastest, mut relative) = (0.0f64, 0.0f64);
        for k in 0..n {
            let dv = match per_particle {
                None => uniform,
                Some((ax, ay, az)) => [ax[k] * dt, ay[k] * dt, az[k] * dt],
            };
            let v = [vx[k] + dv[0], vy[k] + dv[1], vz[k] + dv[2]];
            (vx[k], vy[k], vz[k]) = (v[0], v[1], v[2]);
            fastest = larger(fastest, v[0].abs() + v[1].abs() + v[2].abs());
            relative = larger(
                relative,
                (v[0] - u[0]).abs() + (v[1] - u[1]).abs() + (v[2] - u[2]).abs(),
            );
            packed[k].0 = [x[k], y[k], z[k], v[0], v[1], v[2]];
        }
        (fastest, relative)
    }

    /// [`Self::slots`] of every sphere, block by block of [`BLOCK`] slots (side by side
    /// on `threads`), into `packed` (one line a slot).
    pub(super) fn blocks(
        self,
        threads: &Threads,
        s: &mut Spheres,
        packed: &mut Vec<Packed>,
    ) -> (f64, f64) {
        let n = s.len();
        packed.resize(n, Packed::default());
        let tasks: Vec<KickBlock<'_>> = (s.x[..n].chunks(BLOCK))
            .zip(s.y[..n].chunks(BLOCK))
            .zip(s.z[..n].chunks(BLOCK))
            .zip(s.vx[..n].chunks_mut(BLOCK))
            .zip(s.vy[..n].chunks_mut(BLOCK))
            .zip(s.vz[..n].chunks_mut(BLOCK))
            .zip(packed.chunks_mut(BLOCK))
            .enumerate()
            .map(|(b, ((((((x, y), z), vx), vy), vz), packed))| KickBlock {
                first: b * BLOCK,
                x,
                y,
                z,
                vx,
                vy,
                vz,
                packed,
            })
            .collect();
        let mut speeds = Vec::new();
        threads.map_in_order(tasks, |b| self.block(b), &mut speeds);
        (speeds.iter()).fold((0.0f64, 0.0f64), |(f, r), &(fb, rb)| {
            (larger(f, fb), larger(r, rb))
        })
    }
}

/// Slots a task of the kick, the flight or the wall search takes at a time: fixed, so
/// that what the tasks find and sum comes in an order no thread count changes.
pub(super) const BLOCK: usize = 4096;

/// A block of slots for the kick: the positions to pack, the velocities to kick.
struct KickBlock<'s> {
    /// Its first slot.
    first: usize,
    x: &'s [f64],
    y: &'s [f64],
    z: &'s [f64],
    vx: &'s mut [f64],
    vy: &'s mut [f64],
    vz: &'s mut [f64],
    packed: &'s mut [Packed],
}

/// The largest `|v|_1` and `|v - u|_1` [m/s] (as [`kick`] returns them).
pub(super) fn speeds(s: &Spheres, u: [f64; 3]) -> (f64, f64) {
    let (mut fastest, mut relative) = (0.0f64, 0.0f64);
    for k in 0..s.len() {
        let v = [s.vx[k], s.vy[k], s.vz[k]];
        fastest = larger(fastest, v[0].abs() + v[1].abs() + v[2].abs());
        relative = larger(
            relative,
            (v[0] - u[0]).abs() + (v[1] - u[1]).abs() + (v[2] - u[2]).abs(),
        );
    }
    (fastest, relative)
}

/// The larger of two numbers that are not NaN, in one instruction (`f64::max` spends
/// several on NaN).
#[inline(always)]
pub(super) fn larger(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// Pass 2 of the pair search and the walls: what the sub-step's screened pairs and
/// the spheres near a wall give, collected.
#[derive(Debug)]
pub(super) struct Found<'a> {
    pub candidates: &'a mut Vec<Candidate>,
    pub overlapping: &'a mut Vec<(u32, u32)>,
    /// The smallest `|r|^2` of an overlapping pair \[m^2\].
    pub closest2: f64,
}

impl Found<'_> {
    /// A pair the screen kept, slots `(a, b)` with ids `ids`, from its packed lines:
    /// overlapping pairs noted, and the contact time within `h` of an approaching one.
    #[inline(always)]
    pub(super) fn pair(
        &mut self,
        pipe: &Pipe3,
        (line_a, line_b): (&Packed, &Packed),
        (a, b): (u32, u32),
        ids: (u32, u32),
        (d2, h): (f64, f64),
    ) {
        let (r2, w, rw) = separation(pipe, &line_a.0, &line_b.0);
        let c = r2 - d2;
        if c < 0.0 {
            self.overlapping.push((a, b));
            self.closest2 = self.closest2.min(r2);
        }
        if rw < 0.0 {
            let a2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            if let Some(t) = pair_contact(c, rw, a2, h) {
                self.candidates
                    .push(Candidate::new(t, (a, ids.0), (b, ids.1)));
            }
        }
    }

    /// The wall contacts within `h` of the sphere in slot `k` (id `id`, radius `r`)
    /// from its packed line.
    #[inline]
    pub(super) fn walls(
        &mut self,
        pipe: &Pipe3,
        r: f64,
        line: &Packed,
        (k, id): (u32, u32),
        h: f64,
    ) {
        let [x, y, z, vx, vy, vz] = line.0;
        let candidates = &mut *self.candidates;
        pipe.side_contacts(r, (x, z), (vx, vz), h, |wall, t| {
            candidates.push(Candidate::wall(t, (k, id), wall));
        });
        if !pipe.is_periodic() {
            for (wall, t) in axial_contacts(pipe, r, y, vy, h) {
                candidates.push(Candidate::wall(t, (k, id), wall));
            }
        }
    }
}

/// What one task of [`search_in_chunks`] found.
#[derive(Debug, Clone, Default)]
pub(super) struct ChunkFound {
    candidates: Vec<Candidate>,
    overlapping: Vec<(u32, u32)>,
    closest2: f64,
}

impl ChunkFound {
    /// A [`Found`] that writes into this, emptied.
    fn found(&mut self) -> Found<'_> {
        self.candidates.clear();
        self.overlapping.clear();
        Found {
            candidates: &mut self.candidates,
            overlapping: &mut self.overlapping,
            closest2: f64::INFINITY,
        }
    }
}

/// The workspaces of [`search_in_chunks`]: one a chunk of pairs, one a block of the
/// spheres near a wall.
#[derive(Debug, Clone, Default)]
pub(super) struct ChunkWork {
    pairs: Vec<ChunkFound>,
    walls: Vec<ChunkFound>,
}

impl ChunkWork {
    /// Bytes held (capacity).
    pub(super) fn bytes(&self) -> usize {
        (self.pairs.iter().chain(&self.walls))
            .map(|f| {
                f.candidates.capacity() * std::mem::size_of::<Candidate>()
                    + f.overlapping.capacity() * 8
            })
            .sum()
    }
}

/// The search of a sub-step from the packed lines of every sphere ([`pack`]), chunk by
/// chunk of [`CHUNK`] pairs and block by block of [`BLOCK`] spheres near a wall, side
/// by side on `threads`: the screen ([`Screen::pairs`]) and pass 2 of the pairs it
/// keeps, and the walls ([`Found`]). What the tasks find is gathered in task order,
/// the pairs' before the walls': the same findings in the same order as one pass over
/// the list. `near` must hold one entry a pair; `ids` are the slots' ids.
pub(super) fn search_in_chunks(
    threads: &Threads,
    screen: Screen<'_>,
    (pairs, near_walls, ids): (&[(u32, u32)], &[u32], &[u32]),
    (near, r): (&mut [u32], f64),
    work: &mut ChunkWork,
    found: &mut Found<'_>,
) {
    let (pipe, packed, d2, h) = (screen.pipe, screen.packed, screen.d2, screen.h);
    work.pairs
        .resize_with(pairs.len().div_ceil(CHUNK), ChunkFound::default);
    (work.walls).resize_with(near_walls.len().div_ceil(BLOCK), ChunkFound::default);
    let mut tasks: Vec<SearchTask<'_>> = (pairs.chunks(CHUNK).zip(near.chunks_mut(CHUNK)))
        .zip(work.pairs.iter_mut())
        .enumerate()
        .map(|(c, ((chunk, near), out))| SearchTask::Pairs {
            first: c * CHUNK,
            chunk,
            near,
            out,
        })
        .collect();
    (tasks).extend(
        (near_walls.chunks(BLOCK).zip(work.walls.iter_mut()))
            .map(|(block, out)| SearchTask::Walls { block, out }),
    );
    threads.for_each(tasks, |task| match task {
        SearchTask::Pairs {
            first,
            chunk,
            near,
            out,
        } => {
            let count = if pipe.is_periodic() {
                screen.pairs::<true>(chunk, first, near, 0)
            } else {
                screen.pairs::<false>(chunk, first, near, 0)
            };
            let mut found = out.found();
            for &i in &near[..count] {
                let (a, b) = pairs[i as usize];
                let lines = (&packed[a as usize], &packed[b as usize]);
                let ids = (ids[a as usize], ids[b as usize]);
                found.pair(pipe, lines, (a, b), ids, (d2, h));
            }
            let closest2 = found.closest2;
            out.closest2 = closest2;
        }
        SearchTask::Walls { block, out } => {
            let mut found = out.found();
            for &k in block {
                found.walls(pipe, r, &packed[k as usize], (k, ids[k as usize]), h);
            }
            out.closest2 = f64::INFINITY;
        }
    });
    for part in work.pairs.iter().chain(&work.walls) {
        found.candidates.extend_from_slice(&part.candidates);
        found.overlapping.extend_from_slice(&part.overlapping);
        found.closest2 = found.closest2.min(part.closest2);
    }
}

/// A task of [`search_in_chunks`]: a chunk of the list's pairs from index `first`, or
/// a block of the spheres near a wall.
enum SearchTask<'a> {
    Pairs {
        first: usize,
        chunk: &'a [(u32, u32)],
        near: &'a mut [u32],
        out: &'a mut ChunkFound,
    },
    Walls {
        block: &'a [u32],
        out: &'a mut ChunkFound,
    },
}

/// Pairs screened at a time when the kick runs with the search: a chunk's spheres and
/// the layer ahead of them stay within the core's second-level cache.
const CHUNK: usize = 4096;

/// Spheres the kick's working lines hold, besides the seam's: the chunk being screened
/// and the layers it reads, with room to spare (512 kB).
const WINDOW: usize = 8192;

/// How the kick and the first sub-step's pair search run together, chunk by chunk of a
/// neighbour list's pairs: before chunk `c` the kick has gone up to `frontier[c]`, and
/// the packed lines live in a window of `WINDOW` lines reused in turn, so that they
/// never leave the cache (nor cost the memory traffic of a line a sphere). With the
/// storage in the list's cell order (axial layer by layer) a chunk reads spheres at
/// most about a layer ahead of its own; the pairs across a periodic pipe's seam (layer
/// 0 with the last) read the end of the storage, whose lines are kicked first and kept
/// apart. A list in no such order gets a window of every sphere (and is right all the
/// same).
#[derive(Debug, Clone, Default)]
pub(super) struct ScreenPlan {
    /// Made for the list the stepper holds (forgotten at each build).
    ready: bool,
    /// Slots from `tail` on are kicked first; their lines follow the window.
    tail: usize,
    /// Lines in the window: `WINDOW`, or every slot below `tail`.
    window: usize,
    /// `frontier[c]`: every slot below `tail` that chunk `c` or one before it reads
    /// is below it.
    frontier: Vec<u32>,
    /// The list's pairs as indices of their lines (`line_of`).
    lines: Vec<(u32, u32)>,
    /// The packed lines: the window, then the tail.
    packed: Vec<Packed>,
}

impl ScreenPlan {
    /// Forgets the plan (the list was built again or restored).
    pub(super) fn forget(&mut self) {
        self.ready = false;
    }

    /// Bytes held (capacity).
    pub(super) fn bytes(&self) -> usize {
        self.frontier.capacity() * 4
            + self.lines.capacity() * 8
            + self.packed.capacity() * std::mem::size_of::<Packed>()
    }

    /// The line of slot `k`.
    #[inline]
    fn line_of(&self, k: usize) -> usize {
        line_of(self.tail, self.window, k)
    }

    /// The plan for `pairs` of `n` spheres: the tail from the smallest far end of a
    /// pair whose ends are more than `n / 2` slots apart; the window of `WINDOW` lines
    /// if no chunk reads a slot that many below its frontier.
    fn make(&mut self, pairs: &[(u32, u32)], n: usize) {
        self.tail = pairs
            .iter()
            .filter(|&&(a, b)| a.abs_diff(b) as usize > n / 2)
            .map(|&(a, b)| a.max(b) as usize)
            .min()
            .unwrap_or(n);
        self.frontier.clear();
        let (mut frontier, mut fits) = (0, true);
        for chunk in pairs.chunks(CHUNK) {
            let mut lowest = usize::MAX;
            for &(a, b) in chunk {
                for k in [a as usize, b as usize] {
                    if k < self.tail {
                        frontier = frontier.max(k + 1);
                        lowest = lowest.min(k);
                    }
                }
            }
            fits &= lowest == usize::MAX || frontier - lowest <= WINDOW;
            self.frontier.push(frontier as u32);
        }
        self.window = if fits { WINDOW } else { self.tail.max(1) };
        let (tail, window) = (self.tail, self.window);
        let line = |k: u32| line_of(tail, window, k as usize) as u32;
        self.lines.clear();
        self.lines
            .extend(pairs.iter().map(|&(a, b)| (line(a), line(b))));
        self.packed.clear();
        self.packed
            .resize(self.window + (n - self.tail), Packed::default());
        self.ready = true;
    }

    /// [`Kick::slots`] over `range` (below the tail, or the tail), into the lines.
    fn kick(&mut self, s: &mut Spheres, kick: Kick<'_>, range: Range<usize>) -> (f64, f64) {
        let mut speeds = (0.0f64, 0.0f64);
        let mut k = range.start;
        while k < range.end {
            let line = self.line_of(k);
            // Up to the window's end (or the range's): consecutive lines.
            let end = if k >= self.tail {
                range.end
            } else {
                range.end.min(k + self.window - line)
            };
            let (fastest, relative) =
                kick.slots(s, k..end, &mut self.packed[line..line + (end - k)]);
            speeds = (larger(speeds.0, fastest), larger(speeds.1, relative));
            k = end;
        }
        speeds
    }

    /// [`Kick::slots`] over every sphere with the first sub-step's pair search at the
    /// horizon `h`, chunk by chunk: the screen of `pairs` ([`Screen::pairs`]), pass 2
    /// of the pairs it keeps and the walls of the spheres in `near_walls`
    /// ([`Found`]). The same velocities, largest speeds (returned) and findings, to
    /// the bit, as the kick, then the screen, then pass 2 and the walls; only the
    /// candidates come in another order, which their sort does not see (their keys
    /// differ). `near` must hold one entry a pair.
    pub(super) fn kick_and_search(
        &mut self,
        s: &mut Spheres,
        kick: Kick<'_>,
        (pipe, pairs, near_walls): (&Pipe3, &[(u32, u32)], &[u32]),
        (d2, h, r): (f64, f64, f64),
        near: &mut [u32],
        found: &mut Found<'_>,
    ) -> (f64, f64) {
        let n = s.len();
        if !self.ready {
            self.make(pairs, n);
        }
        let speeds = self.kick(s, kick, self.tail..n);
        let first_below_tail = near_walls.partition_point(|&k| (k as usize) < self.tail);
        for &k in &near_walls[first_below_tail..] {
            let line = &self.packed[self.line_of(k as usize)];
            found.walls(pipe, r, line, (k, s.id[k as usize]), h);
        }
        let mut front = Front {
            kicked: 0,
            walls_done: 0,
            speeds,
        };
        let mut count = 0;
        for (c, chunk) in pairs.chunks(CHUNK).enumerate() {
            self.advance(
                s,
                kick,
                &mut front,
                self.frontier[c] as usize,
                (pipe, near_walls, r, h),
                found,
            );
            let lines = &self.lines[c * CHUNK..c * CHUNK + chunk.len()];
            let screen = Screen {
                pipe,
                packed: &self.packed,
                d2,
                h,
            };
            let before = count;
            count = if pipe.is_periodic() {
                screen.pairs::<true>(lines, c * CHUNK, near, count)
            } else {
                screen.pairs::<false>(lines, c * CHUNK, near, count)
            };
            for &i in &near[before..count] {
                let (la, lb) = self.lines[i as usize];
                let (a, b) = pairs[i as usize];
                found.pair(
                    pipe,
                    (&self.packed[la as usize], &self.packed[lb as usize]),
                    (a, b),
                    (s.id[a as usize], s.id[b as usize]),
                    (d2, h),
                );
            }
        }
        self.advance(
            s,
            kick,
            &mut front,
            self.tail,
            (pipe, near_walls, r, h),
            found,
        );
        front.speeds
    }

    /// Kicks from `front.kicked` to `to` (below the tail) half a window at a time, each
    /// piece's spheres near a wall searched while their lines are in the window.
    fn advance(
        &mut self,
        s: &mut Spheres,
        kick: Kick<'_>,
        front: &mut Front,
        to: usize,
        (pipe, near_walls, r, h): (&Pipe3, &[u32], f64, f64),
        found: &mut Found<'_>,
    ) {
        while front.kicked < to {
            let end = to.min(front.kicked + self.window.div_ceil(2));
            let (fastest, relative) = self.kick(s, kick, front.kicked..end);
            front.speeds = (
                larger(front.speeds.0, fastest),
                larger(front.speeds.1, relative),
            );
            front.kicked = end;
            while let Some(&k) = near_walls.get(front.walls_done) {
                let k = k as usize;
                if k >= end {
                    break;
                }
                found.walls(
                    pipe,
                    r,
                    &self.packed[self.line_of(k)],
                    (k as u32, s.id[k]),
                    h,
                );
                front.walls_done += 1;
            }
        }
    }
}

/// The line of slot `k` in a [`ScreenPlan`]'s lines: the window's `k mod window`
/// below the tail, after the window from the tail on.
#[inline]
fn line_of(tail: usize, window: usize, k: usize) -> usize {
    if k >= tail {
        window + (k - tail)
    } else {
        k % window
    }
}

/// How far [`ScreenPlan::kick_and_search`] has kicked, searched the walls (an index of
/// the spheres near a wall) and the largest speeds so far.
#[derive(Debug, Clone, Copy)]
struct Front {
    kicked: usize,
    walls_done: usize,
    speeds: (f64, f64),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Axial, Random};
    use crate::pipe3d::Shape;

    #[test]
    fn the_two_lane_screen_finds_the_same_pairs() {
        // Random spheres in a short periodic pipe (pairs across the seam, overlapping,
        // approaching, receding), every pair of a random subset: the same indices as
        // the pair-by-pair screen, for an odd and an even number of pairs.
        let pipe = Pipe3 {
            shape: Shape::Square,
            width: 0.02,
            height: 0.02,
            axial: Axial::Periodic,
        };
        let mut random = Random::new(9);
        let packed: Vec<Packed> = (0..300)
            .map(|_| {
                Packed(std::array::from_fn(|i| match i {
                    0..=2 => random.uniform(0.0, 0.02),
                    _ => random.uniform(-3.0, 3.0),
                }))
            })
            .collect();
        let pairs: Vec<(u32, u32)> = (0..5001)
            .map(|_| {
                (
                    (random.next_u64() % 300) as u32,
                    (random.next_u64() % 300) as u32,
                )
            })
            .collect();
        for (d2, h) in [(9e-6, 1e-5), (4e-5, 1e-3)] {
            let screen = Screen {
                pipe: &pipe,
                packed: &packed,
                d2,
                h,
            };
            for len in [5001, 5000] {
                let (mut one, mut two) = (vec![0; len], vec![0; len]);
                let found_one = screen.one_at_a_time::<true>(&pairs[..len], 0, 0, &mut one, 0);
                let found_two = screen.pairs::<true>(&pairs[..len], 0, &mut two, 0);
                assert!(found_one > 10 && found_one < len / 2, "{found_one}");
                assert_eq!(one[..found_one], two[..found_two]);
                let found_one = screen.one_at_a_time::<false>(&pairs[..len], 0, 0, &mut one, 0);
                let found_two = screen.pairs::<false>(&pairs[..len], 0, &mut two, 0);
                assert_eq!(one[..found_one], two[..found_two]);
            }
        }
    }

    #[test]
    fn screen_is_the_scalar_one() {
        // Random pairs in a periodic pipe, some across the seam: the screen's gap and
        // approach equal the plain scalar expressions to the bit.
        let pipe = Pipe3 {
            shape: Shape::Round,
            width: 0.06,
            height: 0.9,
            axial: Axial::Periodic,
        };
        let mut random = Random::new(2);
        let d2 = 9e-6;
        for _ in 0..10_000 {
            let mut line = || {
                Packed(std::array::from_fn(|i| match i {
                    1 => random.uniform(0.0, 0.9),
                    0 | 2 => random.uniform(0.0, 0.06),
                    _ => random.uniform(-2.0, 2.0),
                }))
            };
            let (a, b) = (line(), line());
            let (pa, pb) = (&a.0, &b.0);
            let r = [
                pa[0] - pb[0],
                pipe.nearest_image(pa[1] - pb[1]),
                pa[2] - pb[2],
            ];
            let w = [pa[3] - pb[3], pa[4] - pb[4], pa[5] - pb[5]];
            let c = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - d2;
            let rw = r[0] * w[0] + r[1] * w[1] + r[2] * w[2];
            let (c2, rw2) = gap_and_approach::<true>(&pipe, &a, &b, d2);
            assert_eq!((c.to_bits(), rw.to_bits()), (c2.to_bits(), rw2.to_bits()));
            let plain = pa[1] - pb[1];
            let r = [r[0], plain, r[2]];
            let c = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - d2;
            let rw = r[0] * w[0] + r[1] * w[1] + r[2] * w[2];
            let (c2, rw2) = gap_and_approach::<false>(&pipe, &a, &b, d2);
            assert_eq!((c.to_bits(), rw.to_bits()), (c2.to_bits(), rw2.to_bits()));
        }
    }

    #[test]
    fn the_kick_with_the_search_is_the_kick_then_the_search() {
        // Spheres in a pipe long enough for many chunks and more than a window of
        // lines, stored in the list's order (the seam's pairs then read the end of the
        // storage) or not; per-particle accelerations; two horizons: the same
        // velocities, largest speeds, overlapping pairs (in order), closest approach
        // and candidates (as a set), to the bit.
        use crate::pipe3d::lattice;
        use crate::pipe3d::neighbours::NeighbourList;
        let (d, skin) = (0.003, 0.00045);
        let r = 0.5 * d;
        for axial in [Axial::Periodic, Axial::Closed] {
            for in_order in [true, false] {
                let pipe = Pipe3 {
                    shape: Shape::Round,
                    width: 0.03,
                    height: 1.2,
                    axial,
                };
                let mut random = Random::new(5);
                let mut s = lattice(&pipe, 0.0033, 0.0135, 1.2, usize::MAX);
                s.give_uniform_velocities(5.0, &mut random);
                let mut list = NeighbourList::default();
                if in_order {
                    let order = list
                        .spatial_order(&Threads::One, &pipe, &s, d, skin)
                        .to_vec();
                    s.permute(&order, &mut Vec::new());
                    list.build_reordered(&Threads::One, &pipe, &s, d, skin);
                } else {
                    let order: Vec<u32> = (0..s.len() as u32).rev().collect();
                    s.permute(&order, &mut Vec::new());
                    list.build(&pipe, &s, d, skin);
                }
                let n = s.len();
                let (pairs, near_walls) = (list.pairs(), list.near_walls());
                assert!(pairs.len() > 8 * CHUNK && n > 2 * WINDOW, "{}", pairs.len());
                assert!(near_walls.len() > n / 10, "{}", near_walls.len());
                let a: Vec<Vec<f64>> = (0..3)
                    .map(|_| (0..n).map(|_| random.uniform(-20.0, 20.0)).collect())
                    .collect();
                let forcing = Forcing3::PerParticle {
                    ax: &a[0],
                    ay: &a[1],
                    az: &a[2],
                };
                for h in [5e-5, 2e-4] {
                    let (mut one, mut two) = (s.clone(), s.clone());
                    let (mut mean_one, mut mean_two) = ([0.1, -0.2, 0.3], [0.1, -0.2, 0.3]);
                    let (mut packed, mut near) = (Vec::new(), vec![0; pairs.len()]);
                    let speeds_one = kick(
                        &Threads::One,
                        &mut one,
                        forcing,
                        h,
                        &mut mean_one,
                        &mut packed,
                    );
                    let screen = Screen {
                        pipe: &pipe,
                        packed: &packed,
                        d2: d * d,
                        h,
                    };
                    let count = if pipe.is_periodic() {
                        screen.pairs::<true>(pairs, 0, &mut near, 0)
                    } else {
                        screen.pairs::<false>(pairs, 0, &mut near, 0)
                    };
                    let (mut candidates_one, mut overlapping_one) = (Vec::new(), Vec::new());
                    let mut found_one = Found {
                        candidates: &mut candidates_one,
                        overlapping: &mut overlapping_one,
                        closest2: f64::INFINITY,
                    };
                    for &i in &near[..count] {
                        let (a, b) = pairs[i as usize];
                        let lines = (&packed[a as usize], &packed[b as usize]);
                        let ids = (one.id[a as usize], one.id[b as usize]);
                        found_one.pair(&pipe, lines, (a, b), ids, (d * d, h));
                    }
                    for &k in near_walls {
                        let id = one.id[k as usize];
                        found_one.walls(&pipe, r, &packed[k as usize], (k, id), h);
                    }
                    let closest_one = found_one.closest2;

                    let kick_two = Kick::new(forcing, h, n, &mut mean_two);
                    let (mut candidates_two, mut overlapping_two) = (Vec::new(), Vec::new());
                    let mut found_two = Found {
                        candidates: &mut candidates_two,
                        overlapping: &mut overlapping_two,
                        closest2: f64::INFINITY,
                    };
                    let mut plan = ScreenPlan::default();
                    let speeds_two = plan.kick_and_search(
                        &mut two,
                        kick_two,
                        (&pipe, pairs, near_walls),
                        (d * d, h, r),
                        &mut vec![0; pairs.len()],
                        &mut found_two,
                    );
                    let closest_two = found_two.closest2;

                    // The kick and the search in blocks and chunks, on three threads.
                    let (mut three, mut mean_three) = (s.clone(), [0.1, -0.2, 0.3]);
                    let (mut candidates_three, mut overlapping_three) = (Vec::new(), Vec::new());
                    let mut found_three = Found {
                        candidates: &mut candidates_three,
                        overlapping: &mut overlapping_three,
                        closest2: f64::INFINITY,
                    };
                    let speeds_three = {
                        let (mut packed, mut near) = (Vec::new(), vec![0; pairs.len()]);
                        let mean = &mut mean_three;
                        let threads = &Threads::new(3).unwrap();
                        let speeds = kick(threads, &mut three, forcing, h, mean, &mut packed);
                        let screen = Screen {
                            pipe: &pipe,
                            packed: &packed,
                            d2: d * d,
                            h,
                        };
                        let mut work = ChunkWork::default();
                        search_in_chunks(
                            threads,
                            screen,
                            (pairs, near_walls, &three.id),
                            (&mut near, r),
                            &mut work,
                            &mut found_three,
                        );
                        speeds
                    };
                    let closest_three = found_three.closest2;
                    assert_eq!(mean_one, mean_three);
                    assert_eq!(speeds_one, speeds_three);
                    assert_eq!(overlapping_one, overlapping_three);
                    assert_eq!(closest_one.to_bits(), closest_three.to_bits());
                    let exact = |c: &[Candidate]| -> Vec<(u128, u64, u32, u32)> {
                        c.iter()
                            .map(|c| (c.key, c.time.to_bits(), c.a, c.b))
                            .collect()
                    };
                    assert_eq!(exact(&candidates_one), exact(&candidates_three));
                    assert_eq!(
                        (&one.vx, &one.vy, &one.vz),
                        (&three.vx, &three.vy, &three.vz)
                    );

                    assert!(count > 200, "{count}");
                    assert!(candidates_one.len() > 200, "{}", candidates_one.len());
                    assert!(candidates_one.iter().any(|c| c.b() >= super::super::WALL));
                    // In the list's order the kick goes chunk by chunk through a
                    // window; the seam's far ends, the last layer, are kicked first.
                    if in_order {
                        assert_eq!(plan.window, WINDOW);
                        assert!(plan.frontier[0] as usize <= n / 8, "{}", plan.frontier[0]);
                        let seam = pipe.is_periodic();
                        assert_eq!(plan.tail < n, seam, "{} of {n}", plan.tail);
                        assert!(plan.tail >= n - n / 50, "{} of {n}", plan.tail);
                    }
                    assert_eq!(mean_one, mean_two);
                    assert_eq!(speeds_one, speeds_two);
                    assert_eq!(overlapping_one, overlapping_two);
                    assert_eq!(closest_one.to_bits(), closest_two.to_bits());
                    let keys = |c: &[Candidate]| {
                        let mut keys: Vec<(u128, u64, u32, u32)> = c
                            .iter()
                            .map(|c| (c.key, c.time.to_bits(), c.a, c.b))
                            .collect();
                        keys.sort_unstable();
                        keys
                    };
                    assert_eq!(keys(&candidates_one), keys(&candidates_two));
                    assert_eq!((one.vx, one.vy, one.vz), (two.vx, two.vy, two.vz));
                }
            }
        }
    }
}
