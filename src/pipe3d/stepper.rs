//! The collision step of hard spheres in a 3-D pipe: the paper's simplified scheme
//! (docs/model.md §2.4) with the three-parameter law of §2.3 in its 3-D form.
//!
//! One step `dt`: the suspension kick `v += a dt`, then sub-steps of straight flight
//! (kick-drift). In each sub-step the approaching pairs and sphere-wall pairs that touch
//! within it are found (pairs from the [`NeighbourList`]), sorted by contact time (ties
//! by slot), and resolved in that order, a sphere taking at most one pair collision per
//! sub-step; a sphere deflected by a pair collision is checked against the walls for
//! the rest of the sub-step. Pairs found overlapping at the start are resolved at once
//! and then pushed apart to contact along their line of centres, half each (§2.5). The
//! TC model makes a collision within `t_c` of either partner's previous one elastic
//! and smooth.
//!
//! Positions are kept as a virtual start state: a sphere at `x` with velocity `v` is
//! at `x + v tau` at time `tau` of the sub-step, so a velocity jump `dv` at `tau` is
//! `v += dv, x -= dv tau`.
//!
//! With `scheme = EventDriven` each sub-step resolves every collision in time order
//! instead (`stepper/event_driven.rs`).
//!
//! The kick runs with the first sub-step's search of pairs and walls, chunk by chunk
//! of the neighbour list, while the spheres it reads are in cache
//! (`stepper/screen.rs`); the numbers are those of one pass after the other.
//!
//! Everything runs in a fixed order (slots, sorted keys), so a run is reproducible to
//! the bit. On threads ([`Stepper3::set_threads`]) the kick, the list's build, the
//! search and the flight run as tasks fixed by the data (blocks of slots, groups of
//! cells, chunks of pairs), gathered in task order: the same numbers on any count.

use super::geometry::{wall_axial_velocity, Pipe3, FLOOR, LID};
use super::neighbours::NeighbourList;
use super::particles::Spheres;
use super::resting::{ContactImpulse3, ContactSolver3, Solve, NEAR};
use crate::collisions::sleep::{Sleep, SleepState, WallShare};
use crate::collisions::{frictional_impulse, CollisionScheme, Partner, Solid};
use crate::parallel::Threads;
use crate::particles::{ContactLaw, ParticleProperties};
use event_driven::{Partners, Queued3};
use screen::{
    kick, larger, pack, search_in_chunks, speeds, ChunkWork, Found, Kick, Packed, Screen,
    ScreenPlan, BLOCK,
};
use std::collections::BinaryHeap;

mod event_driven;
mod screen;

/// Settings of the 3-D collision step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings3 {
    /// How the collisions of a sub-step are resolved: the paper's simplified scheme
    /// (each sphere at most once) or event-driven (every collision in time order).
    pub scheme: CollisionScheme,
    /// Event-driven scheme: most events a sphere on average in one sub-step.
    pub max_events_per_particle: u32,
    /// Simplified scheme: passes over a sub-step's contacts. 1 is Ouyang & Li's rule
    /// (each sphere once); with more, the pairs skipped because a partner had collided
    /// are predicted again from the later of the partners' last collisions and
    /// resolved in a further pass.
    pub collision_passes: u32,
    /// TC model's contact duration t_c \[s\] (0: off).
    pub contact_time: f64,
    /// Push pairs found overlapping apart to contact (docs/model.md §2.5).
    pub separate_overlaps: bool,
    /// Skin of the neighbour list, in particle diameters.
    pub skin: f64,
    /// Put the storage in the order of the list's cells at each build (neighbours
    /// close in memory). Results do not depend on it: collisions are ordered by id.
    pub spatial_order: bool,
    /// Resting contacts by the contact solve ([`super::resting`]) instead of impulses
    /// alone.
    pub contact_solve: bool,
    /// Sweep bound of the contact solve and of its position correction.
    pub contact_sweeps: u32,
    /// With the contact solve: islands of spheres at rest sleep
    /// (`collisions/sleep.rs`).
    pub sleep: bool,
    /// With the contact solve: constant rolling resistance mu_r (0: none).
    pub rolling_resistance: f64,
    /// Unit vector against gravity: the contact solve and the position correction
    /// go through the contacts from the bottom up along it (`y`, `[0, 1, 0]`, in a
    /// vertical pipe).
    pub up: [f64; 3],
    /// Axial velocity of the side walls [m/s]: they slide past the spheres (the floor
    /// and the lid of a closed pipe stay at rest).
    pub wall_velocity: f64,
}

impl Default for Settings3 {
    fn default() -> Self {
        Settings3 {
            scheme: CollisionScheme::Simplified,
            max_events_per_particle: 100,
            collision_passes: 1,
            contact_time: 1.0e-6,
            separate_overlaps: true,
            skin: 0.15,
            spatial_order: true,
            contact_solve: false,
            contact_sweeps: 50,
            sleep: false,
            rolling_resistance: 0.0,
            up: [0.0, 1.0, 0.0],
            wall_velocity: 0.0,
        }
    }
}

/// The accelerations between collisions [m/s^2].
#[derive(Debug, Clone, Copy)]
pub enum Forcing3<'a> {
    /// The same for every sphere (gravity alone).
    Uniform([f64; 3]),
    /// One per sphere.
    PerParticle {
        ax: &'a [f64],
        ay: &'a [f64],
        az: &'a [f64],
    },
}

impl Forcing3<'_> {
    /// The acceleration of the sphere in slot `k` [m/s^2].
    #[inline]
    fn of(&self, k: usize) -> [f64; 3] {
        match *self {
            Forcing3::Uniform(a) => a,
            Forcing3::PerParticle { ax, ay, az } => [ax[k], ay[k], az[k]],
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats3 {
    /// Pair collisions resolved.
    pub pair_collisions: u64,
    /// Wall collisions resolved.
    pub wall_collisions: u64,
    /// Largest overlap found at the start of a sub-step, / d_p.
    pub max_overlap: f64,
    /// Overlapping pairs pushed apart.
    pub separated_pairs: u64,
    /// Collision sub-steps.
    pub substeps: u32,
    /// Neighbour list builds.
    pub list_builds: u32,
    /// Whether the slots were reordered ([`Stepper3::permutation`]): a caller holding
    /// data per slot across steps must reorder it the same way.
    pub reordered: bool,
    /// Centres found beyond a side wall at the end of a sub-step and put back on it
    /// (an overlap push against the wall, round-off).
    pub wall_corrections: u64,
    /// Axial momentum the side walls gave the spheres, per unit particle mass [m/s].
    pub side_wall_axial: f64,
    /// Axial momentum the floor gave the spheres, per unit particle mass [m/s].
    pub floor_axial: f64,
    /// Contacts in the contact solve.
    pub resting_contacts: u64,
    /// Its Gauss-Seidel sweeps.
    pub contact_sweeps: u64,
    /// Solves whose velocity changes were scaled back to keep the energy bound.
    pub contact_restarts: u64,
    /// Event-driven sub-steps stopped at the bound on events.
    pub event_limit_hits: u64,
    /// Spheres asleep at the end of the step.
    pub sleeping: u64,
}

/// A candidate collision: sorted by time, then by the spheres' ids (not their slots,
/// which move when the storage is put in spatial order), so that which collisions a
/// step resolves never depends on where the spheres are stored.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    key: u128,
    time: f64,
    /// Slots of the sphere and its partner (or `WALL + wall`).
    a: u32,
    b: u32,
}

/// Partner ids at and above this are walls (`WALL + id`).
pub(super) const WALL: u32 = u32::MAX - 8;

impl Candidate {
    /// Sphere in slot `a` (id `id_a`) with slot `b` (id `id_b`) or wall `WALL + w`.
    fn new(time: f64, (a, id_a): (u32, u32), (b, id_b): (u32, u32)) -> Self {
        // f64 in total order as an unsigned key (negative times: past contacts); a pair
        // by its smaller id first, so that its orientation in the list does not matter.
        let bits = time.to_bits();
        let ordered = if bits >> 63 == 1 {
            !bits
        } else {
            bits | 1 << 63
        };
        let (first, second) = (id_a.min(id_b), id_a.max(id_b));
        Candidate {
            key: (ordered as u128) << 64 | (first as u128) << 32 | second as u128,
            time,
            a,
            b,
        }
    }
    fn wall(time: f64, (a, id_a): (u32, u32), wall: u32) -> Self {
        let bits = time.to_bits();
        let ordered = if bits >> 63 == 1 {
            !bits
        } else {
            bits | 1 << 63
        };
        Candidate {
            key: (ordered as u128) << 64 | (id_a as u128) << 32 | (WALL + wall) as u128,
            time,
            a,
            b: WALL + wall,
        }
    }
    fn a(self) -> usize {
        self.a as usize
    }
    fn b(self) -> u32 {
        self.b
    }
}

/// Hard spheres' collision step in a 3-D pipe, with its workspaces.
#[derive(Debug, Clone)]
pub struct Stepper3 {
    pipe: Pipe3,
    properties: ParticleProperties,
    settings: Settings3,
    pair_law: ContactLaw,
    wall_law: ContactLaw,
    neighbours: NeighbourList,
    candidates: Vec<Candidate>,
    sorts: SortWork,
    overlapping: Vec<(u32, u32)>,
    /// Pairs of the list that may touch in the sub-step (indices into it).
    near: Vec<u32>,
    /// Positions and velocities packed per sphere for the pair pass.
    packed: Vec<Packed>,
    /// Whether `packed` holds the spheres as they are now (packed by the kick).
    packed_fresh: bool,
    /// The kick and the first sub-step's search together: the plan for the list, and
    /// when the kick searched, its horizon and the largest overlap / d_p it found (the
    /// candidates and overlapping pairs are then in their vectors).
    plan: ScreenPlan,
    searched: Option<(f64, f64)>,
    /// The last step's first sub-step: `(reach, wall_reach)` of its list check.
    last_reach: (f64, f64),
    used: Vec<bool>,
    /// Several passes: the pairs a pass skipped, and each sphere's latest collision
    /// time in the sub-step.
    skipped: Vec<(u32, u32)>,
    last_tau: Vec<f64>,
    /// Mean velocity after the last drift [m/s] (the common motion of the load).
    mean_velocity: [f64; 3],
    /// The last reordering: new slot `m` took old slot `permutation[m]`.
    permutation: Vec<u32>,
    /// The reordering's scratch: one array, or one an array the permute runs on side
    /// by side when on threads.
    scratch: Vec<Vec<f64>>,
    /// The contact solve's workspaces and warm start.
    resting: ContactSolver3,
    /// The event-driven scheme's queue, collision counts and partner rows.
    queue: BinaryHeap<std::cmp::Reverse<Queued3>>,
    counts: Vec<u32>,
    partners: Partners,
    /// Islands at rest that sleep, indexed by the spheres' ids; each slot's sleep and
    /// each id's slot in this step.
    sleep: Sleep<ContactImpulse3>,
    asleep: Vec<bool>,
    slot_of: Vec<u32>,
    /// Where the kick, the list's build, the search and the flight run (one thread, or
    /// side by side on a team's); the workspaces of their tasks.
    threads: Threads,
    chunk_work: ChunkWork,
    flight_sums: Vec<FlightSums>,
}

/// What a [`Stepper3`] carries from one step to the next (for checkpoints); the rest
/// is workspace, overwritten before it is read.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stepper3State {
    /// The neighbour list with its build positions and displacement tracking.
    neighbours: NeighbourList,
    /// Mean velocity after the last drift [m/s].
    mean_velocity: [f64; 3],
    /// The contact solve's impulses of the last step (its warm start).
    resting: Vec<ContactImpulse3>,
    /// Who sleeps (by id) and what the islands keep.
    sleep: SleepState<ContactImpulse3>,
}

impl Stepper3 {
    /// What the next step depends on besides the spheres.
    pub fn state(&self) -> Stepper3State {
        Stepper3State {
            neighbours: self.neighbours.clone(),
            mean_velocity: self.mean_velocity,
            resting: self.resting.previous.clone(),
            sleep: self.sleep.state.clone(),
        }
    }

    /// Continues from `state` (of a stepper of the same pipe and spheres).
    pub fn restore(&mut self, state: Stepper3State) {
        self.neighbours = state.neighbours;
        self.plan.forget();
        self.searched = None;
        self.mean_velocity = state.mean_velocity;
        self.resting.previous = state.resting;
        self.sleep = Sleep::default();
        if self.sleeps() {
            self.sleep.state = state.sleep;
        }
    }

    /// Whether islands at rest sleep (the contact solve with `sleep`).
    fn sleeps(&self) -> bool {
        self.settings.sleep && self.settings.contact_solve
    }

    /// A stepper for spheres of `properties` in `pipe`.
    pub fn new(pipe: Pipe3, properties: ParticleProperties, settings: Settings3) -> Self {
        Stepper3 {
            pipe,
            properties,
            settings,
            pair_law: properties.pair_law(),
            wall_law: properties.wall_law(),
            neighbours: NeighbourList::default(),
            candidates: Vec::new(),
            sorts: SortWork::default(),
            overlapping: Vec::new(),
            near: Vec::new(),
            packed: Vec::new(),
            packed_fresh: false,
            plan: ScreenPlan::default(),
            searched: None,
            last_reach: (0.0, 0.0),
            used: Vec::new(),
            skipped: Vec::new(),
            last_tau: Vec::new(),
            mean_velocity: [0.0; 3],
            permutation: Vec::new(),
            scratch: vec![Vec::new()],
            resting: ContactSolver3::default(),
            queue: BinaryHeap::new(),
            counts: Vec::new(),
            partners: Partners::default(),
            sleep: Sleep::default(),
            asleep: Vec::new(),
            slot_of: Vec::new(),
            threads: Threads::One,
            chunk_work: ChunkWork::default(),
            flight_sums: Vec::new(),
        }
    }

    /// Lets the step's kick, list build, search and flight run side by side on
    /// `threads` (the same numbers to the bit as on one).
    pub fn set_threads(&mut self, threads: Threads) {
        // Scratch for the reordering: one array for each thread, up to all ten.
        self.scratch
            .resize_with(threads.count().clamp(1, 10), Vec::new);
        self.threads = threads;
    }

    /// The last reordering of the slots (when [`Stats3::reordered`]): new slot `m`
    /// holds what old slot `permutation()[m]` held.
    pub fn permutation(&self) -> &[u32] {
        &self.permutation
    }

    /// Pairs in the neighbour list.
    pub fn list_len(&self) -> usize {
        self.neighbours.pairs().len()
    }

    /// The pipe.
    pub fn pipe(&self) -> &Pipe3 {
        &self.pipe
    }

    /// Bytes of the workspaces per sphere, with the spheres' own 80.
    pub fn bytes_per_particle(&self, count: usize) -> f64 {
        let own = 10 * 8;
        let work = self.neighbours.bytes()
            + self.candidates.capacity() * std::mem::size_of::<Candidate>()
            + self.sorts.bytes()
            + self.overlapping.capacity() * 8
            + self.near.capacity() * 4
            + self.packed.capacity() * std::mem::size_of::<Packed>()
            + self.plan.bytes()
            + self.chunk_work.bytes()
            + self.used.capacity()
            + self.skipped.capacity() * 8
            + self.last_tau.capacity() * 8
            + self.permutation.capacity() * 4
            + self.scratch.iter().map(|v| v.capacity() * 8).sum::<usize>()
            + self.queue.capacity() * std::mem::size_of::<Queued3>()
            + self.counts.capacity() * 4
            + self.partners.bytes()
            + self.sleep.bytes()
            + self.asleep.capacity()
            + self.slot_of.capacity() * 4;
        own as f64 + work as f64 / count.max(1) as f64
    }

    /// Advances the spheres from `time` to `time + dt` under `forcing`.
    ///
    /// Panics if a per-particle forcing does not have one entry per sphere (a
    /// programming error).
    pub fn step(&mut self, s: &mut Spheres, forcing: Forcing3<'_>, dt: f64, time: f64) -> Stats3 {
        let n = s.len();
        self.used.resize(n, false);
        let mut stats = Stats3::default();
        if self.sleeps() {
            self.wake_on_forcing(s, forcing, &mut stats);
        }
        let (mut fastest, mut relative) = if self.searches_with_the_kick(n) {
            self.kick_and_search(s, forcing, dt)
        } else {
            let (threads, mean) = (&self.threads, &mut self.mean_velocity);
            let speeds = kick(threads, s, forcing, dt, mean, &mut self.packed);
            self.packed_fresh = true;
            speeds
        };
        if self.sleep.any() {
            let slot_of = &self.slot_of;
            self.sleep.hold(|id| rest(s, slot_of[id] as usize));
            self.packed_fresh = false;
        }
        let d = self.properties.diameter;
        if self.settings.contact_solve {
            (fastest, relative) = self.solve_contacts(s, forcing, dt, &mut stats);
        }
        // Two spheres close in by at most 2 fastest h per sub-step: keep it under d/4.
        let substeps = ((8.0 * fastest * dt / d).ceil()).clamp(1.0, 1.0e6) as u32;
        let h = dt / substeps as f64;
        // How far two spheres close in within a sub-step: 2 h max|v - u|, any u.
        let reach = 2.0 * relative * h;
        self.last_reach = (reach, fastest * h);
        stats.substeps = substeps;
        for sub in 0..substeps {
            self.refresh_list(s, reach, fastest * h, &mut stats);
            self.substep(s, h, time + sub as f64 * h, &mut stats);
        }
        if self.settings.contact_solve {
            let near = (NEAR - 1.0) * d;
            self.refresh_list(s, near, near, &mut stats);
            let sweeps = self.settings.contact_sweeps;
            self.mark_sleepers(s);
            let (pipe, list, asleep) = (&self.pipe, &self.neighbours, &self.asleep);
            let moved = (self.resting).correct_positions(
                s,
                pipe,
                list,
                (d, self.settings.up),
                sweeps,
                asleep,
            );
            self.neighbours.widen(moved);
        }
        if self.sleeps() {
            self.sleep.wake_requested(&mut self.resting.previous);
            stats.sleeping = self.sleep.sleepers();
        }
        stats
    }

    /// Before the kick: each id's slot; the islands whose forcing changed wake; the
    /// islands asleep hand the walls their load for this step.
    fn wake_on_forcing(&mut self, s: &Spheres, forcing: Forcing3<'_>, stats: &mut Stats3) {
        self.sleep.fit(s.len());
        self.map_ids(s);
        let slot_of = &self.slot_of;
        let of_id = |id: usize| forcing.of(slot_of[id] as usize);
        self.sleep
            .wake_on_forcing(of_id, &mut self.resting.previous);
        let (floor, side_axial) = self.sleep.wall_impulses();
        stats.floor_axial += floor;
        stats.side_wall_axial += side_axial;
    }

    /// `self.slot_of`: each id's slot now.
    fn map_ids(&mut self, s: &Spheres) {
        self.slot_of.clear();
        self.slot_of.resize(s.len(), 0);
        for k in 0..s.len() {
            self.slot_of[s.id[k] as usize] = k as u32;
        }
    }

    /// `self.asleep` for the slots as they are now (empty when no sphere sleeps).
    fn mark_sleepers(&mut self, s: &Spheres) {
        self.asleep.clear();
        if self.sleep.any() {
            let sleep = &self.sleep;
            (self.asleep).extend(
                s.id[..s.len()]
                    .iter()
                    .map(|&id| sleep.is_asleep(id as usize)),
            );
        }
    }

    /// After the velocity solve: the sleepers leaned on wake at the end of the step;
    /// who is slow; the islands that fall asleep.
    fn find_sleepers(&mut self, s: &mut Spheres, forcing: Forcing3<'_>, dt: f64) {
        for slot in self.resting.leaned_on() {
            self.sleep.leaned_on(s.id[slot as usize] as usize);
        }
        let (slot_of, radius) = (&self.slot_of, self.properties.radius());
        let speed = |id: usize| {
            let k = slot_of[id] as usize;
            let (v, w) = (s.velocity(k), s.spin(k));
            let spin = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            v[0].abs() + v[1].abs() + v[2].abs() + radius * spin
        };
        let kick = &self.resting.kick;
        self.sleep
            .note_speeds(speed, |id| kick[slot_of[id] as usize]);
        let (mut pairs, mut walls) = (Vec::new(), Vec::new());
        if self.sleep.search_due() {
            let id = |k: u32| s.id[k as usize];
            pairs.extend(self.resting.pairs().map(|(a, b)| (id(a), id(b))));
            walls.extend(self.resting.walls().map(|(a, wall, axial)| {
                let share = WallShare {
                    floor: if wall == FLOOR { axial } else { 0.0 },
                    side_axial: if wall == FLOOR || wall == LID {
                        0.0
                    } else {
                        axial
                    },
                    total: axial,
                };
                (id(a), share)
            }));
        }
        let of_id = |id: usize| forcing.of(slot_of[id] as usize);
        let mut stopped = Vec::new();
        let previous = &mut self.resting.previous;
        (self.sleep).fall_asleep(
            pairs.into_iter(),
            walls.into_iter(),
            of_id,
            |id| stopped.push(id),
            previous,
            dt,
        );
        for id in stopped {
            rest(s, self.slot_of[id] as usize);
        }
    }

    /// Rebuilds the neighbour list unless it holds every pair within `reach` and every
    /// wall within `wall_reach` \[m\]; puts the storage in the list's order when so set
    /// (the step's [`Self::permutation`] composed over its rebuilds).
    fn refresh_list(&mut self, s: &mut Spheres, reach: f64, wall_reach: f64, stats: &mut Stats3) {
        if self
            .neighbours
            .holds(&self.pipe, s.len(), reach, wall_reach)
        {
            return;
        }
        let d = self.properties.diameter;
        let skin = (self.settings.skin * d).max(2.0 * reach);
        if self.settings.spatial_order {
            let order = (self.neighbours).spatial_order(&self.threads, &self.pipe, s, d, skin);
            s.permute_on(&self.threads, order, &mut self.scratch);
            if stats.reordered {
                // Slot m now holds what slot order[m] held, which held permutation[.].
                let before = std::mem::take(&mut self.permutation);
                self.permutation
                    .extend(order.iter().map(|&m| before[m as usize]));
            } else {
                self.permutation.clear();
                self.permutation.extend_from_slice(order);
            }
            stats.reordered = true;
            self.packed_fresh = false;
            if self.sleeps() {
                self.map_ids(s);
            }
            (self.neighbours).build_reordered(&self.threads, &self.pipe, s, d, skin);
        } else {
            self.neighbours.build(&self.pipe, s, d, skin);
        }
        stats.list_builds += 1;
        self.partners.fresh = false;
        self.plan.forget();
        self.searched = None;
    }

    /// Whether the kick searches the first sub-step's contacts as it goes: on one
    /// thread, in the simplified scheme with impulses alone (nothing changes a
    /// velocity between the kick and the search), when the list is likely to hold
    /// through the step (it held the last step's reach; if it is built again all the
    /// same, or the step takes more than one sub-step, the search is redone).
    fn searches_with_the_kick(&self, n: usize) -> bool {
        let (reach, wall_reach) = self.last_reach;
        self.settings.scheme == CollisionScheme::Simplified
            && self.threads.is_one()
            && !self.settings.contact_solve
            && self.neighbours.holds(&self.pipe, n, reach, wall_reach)
    }

    /// The kick with the search of a sub-step of `dt`
    /// ([`ScreenPlan::kick_and_search`]); returns the kick's largest speeds.
    fn kick_and_search(&mut self, s: &mut Spheres, forcing: Forcing3<'_>, dt: f64) -> (f64, f64) {
        let n = s.len();
        let kick = Kick::new(forcing, dt, n, &mut self.mean_velocity);
        let pairs = self.neighbours.pairs();
        self.near.resize(pairs.len(), 0);
        self.candidates.clear();
        self.overlapping.clear();
        let mut found = Found {
            candidates: &mut self.candidates,
            overlapping: &mut self.overlapping,
            closest2: f64::INFINITY,
        };
        let d = self.properties.diameter;
        let speeds = self.plan.kick_and_search(
            s,
            kick,
            (&self.pipe, pairs, self.neighbours.near_walls()),
            (d * d, dt, self.properties.radius()),
            &mut self.near,
            &mut found,
        );
        let overlap = overlap_of(found.closest2, d);
        self.searched = Some((dt, overlap));
        self.packed_fresh = false;
        speeds
    }

    /// The contact solve after the kick ([`super::resting`]); returns the fastest and
    /// relative speeds after it, as [`kick`] does.
    fn solve_contacts(
        &mut self,
        s: &mut Spheres,
        forcing: Forcing3<'_>,
        dt: f64,
        stats: &mut Stats3,
    ) -> (f64, f64) {
        let d = self.properties.diameter;
        let near = (NEAR - 1.0) * d;
        self.refresh_list(s, near, near, stats);
        let n = s.len();
        let kick = &mut self.resting.kick;
        kick.clear();
        match forcing {
            Forcing3::Uniform(a) => kick.resize(n, (a[0].abs() + a[1].abs() + a[2].abs()) * dt),
            Forcing3::PerParticle { ax, ay, az } => {
                kick.extend((0..n).map(|k| (ax[k].abs() + ay[k].abs() + az[k].abs()) * dt))
            }
        }
        let law = Solve {
            diameter: d,
            pair_friction: self.pair_law.friction,
            wall_friction: self.wall_law.friction,
            sweeps: self.settings.contact_sweeps,
            dt,
            rolling: self.settings.rolling_resistance,
            up: self.settings.up,
            wall_velocity: self.settings.wall_velocity,
        };
        self.mark_sleepers(s);
        let report = (self.resting).solve(s, &self.pipe, &self.neighbours, law, &self.asleep);
        if self.sleeps() {
            self.find_sleepers(s, forcing, dt);
        }
        stats.resting_contacts += report.contacts;
        stats.contact_sweeps += report.sweeps;
        stats.contact_restarts += report.restarts;
        stats.side_wall_axial += report.side_wall_axial;
        stats.floor_axial += report.floor_axial;
        self.packed_fresh = false;
        speeds(s, self.mean_velocity)
    }

    fn substep(&mut self, s: &mut Spheres, h: f64, start: f64, stats: &mut Stats3) {
        if self.settings.scheme == CollisionScheme::EventDriven {
            self.event_driven_substep(s, h, start, stats);
            stats.wall_corrections += self.drift(s, h);
            return;
        }
        let overlap = self.find_candidates(s, h);
        stats.max_overlap = stats.max_overlap.max(overlap);
        let passes = self.settings.collision_passes.max(1);
        if passes > 1 {
            self.last_tau.clear();
            self.last_tau.resize(s.len(), 0.0);
        }
        let mut candidates = std::mem::take(&mut self.candidates);
        for pass in 1..=passes {
            sort_candidates(&mut candidates, &mut self.sorts);
            self.skipped.clear();
            self.resolve_candidates(s, &candidates, pass < passes, h, start, stats);
            if self.skipped.is_empty() || pass == passes {
                break;
            }
            self.used.iter_mut().for_each(|u| *u = false);
            self.predict_skipped(s, &mut candidates, h);
        }
        self.candidates = candidates;
        if self.settings.separate_overlaps {
            stats.separated_pairs += self.separate_overlaps(s);
        }
        stats.wall_corrections += self.drift(s, h);
    }

    /// Resolves sorted candidates, a sphere at most once a pass; the pairs skipped for
    /// that go to `self.skipped` when `keep_skipped`.
    fn resolve_candidates(
        &mut self,
        s: &mut Spheres,
        candidates: &[Candidate],
        keep_skipped: bool,
        h: f64,
        start: f64,
        stats: &mut Stats3,
    ) {
        for &c in candidates {
            let (a, partner) = (c.a(), c.b());
            let tau = c.time.max(0.0);
            if partner >= WALL {
                if !self.used[a] && self.resolve_wall(s, a, partner - WALL, tau, start + tau, stats)
                {
                    self.mark(a, tau);
                    stats.wall_collisions += 1;
                }
                continue;
            }
            let b = partner as usize;
            if self.used[a] || self.used[b] {
                if keep_skipped {
                    self.skipped.push((c.a, partner));
                }
                continue;
            }
            if self.resolve_pair(s, a, b, tau, start + tau) {
                self.used[a] = true;
                self.used[b] = true;
                self.mark(a, tau);
                self.mark(b, tau);
                stats.pair_collisions += 1;
                stats.wall_collisions += self.walls_after_pair(s, a, tau, h, start, stats);
                stats.wall_collisions += self.walls_after_pair(s, b, tau, h, start, stats);
            }
        }
    }

    /// The time of a sphere's latest collision in the sub-step (several passes only).
    #[inline]
    fn mark(&mut self, k: usize, tau: f64) {
        if let Some(t) = self.last_tau.get_mut(k) {
            *t = t.max(tau);
        }
    }

    /// The next pass's candidates: the skipped pairs' contacts from the later of the
    /// partners' last collisions.
    fn predict_skipped(&mut self, s: &Spheres, candidates: &mut Vec<Candidate>, h: f64) {
        let d2 = self.properties.diameter.powi(2);
        candidates.clear();
        for &(a, b) in &self.skipped {
            let (ka, kb) = (a as usize, b as usize);
            let from = self.last_tau[ka].max(self.last_tau[kb]);
            let r = self.separation_at(s, ka, kb, from);
            let (va, vb) = (s.velocity(ka), s.velocity(kb));
            let w = [va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]];
            let rw = r[0] * w[0] + r[1] * w[1] + r[2] * w[2];
            if rw >= 0.0 {
                continue;
            }
            let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            let w2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
            if let Some(t) = pair_contact(r2 - d2, rw, w2, h - from) {
                let time = from + t.max(0.0);
                candidates.push(Candidate::new(time, (a, s.id[ka]), (b, s.id[kb])));
            }
        }
    }

    /// Candidates of the sub-step `h` into `self.candidates`, overlapping pairs into
    /// `self.overlapping`; returns the largest overlap / d_p. The kick may have found
    /// them already for a sub-step of this `h`.
    fn find_candidates(&mut self, s: &Spheres, h: f64) -> f64 {
        if let Some((at, overlap)) = self.searched.take() {
            if at == h {
                return overlap;
            }
        }
        self.candidates.clear();
        self.overlapping.clear();
        let d = self.properties.diameter;
        // Pass 1, without a branch ([`Screen`]): the pairs that overlap or may touch by
        // h. Whether a pair approaches is a coin toss the branch predictor cannot learn;
        // as a branch it cost a fifth of the step. Each sphere's position and velocity
        // are first packed into one cache line: a pair then reads two lines, not twelve
        // scattered numbers. Pass 2: those few. Walls: only the spheres that were near
        // one at the list's build can reach one.
        if !self.packed_fresh {
            pack(&self.threads, s, &mut self.packed);
        }
        self.packed_fresh = false; // the collisions and the flight move the spheres
        let screen = Screen {
            pipe: &self.pipe,
            packed: &self.packed,
            d2: d * d,
            h,
        };
        let pairs = self.neighbours.pairs();
        self.near.resize(pairs.len(), 0);
        let mut found = Found {
            candidates: &mut self.candidates,
            overlapping: &mut self.overlapping,
            closest2: f64::INFINITY,
        };
        search_in_chunks(
            &self.threads,
            screen,
            (pairs, self.neighbours.near_walls(), &s.id),
            (&mut self.near, self.properties.radius()),
            &mut self.chunk_work,
            &mut found,
        );
        overlap_of(found.closest2, d)
    }

    /// `x_a - x_b` at `tau` of the sub-step (the nearest image along a periodic axis).
    #[inline]
    fn separation_at(&self, s: &Spheres, a: usize, b: usize, tau: f64) -> [f64; 3] {
        let at = |k: usize| {
            [
                s.x[k] + s.vx[k] * tau,
                s.y[k] + s.vy[k] * tau,
                s.z[k] + s.vz[k] * tau,
            ]
        };
        let (pa, pb) = (at(a), at(b));
        [
            pa[0] - pb[0],
            self.pipe.nearest_image(pa[1] - pb[1]),
            pa[2] - pb[2],
        ]
    }

    /// Resolves the pair `(a, b)` at `tau`; false if it no longer approaches.
    fn resolve_pair(&mut self, s: &mut Spheres, a: usize, b: usize, tau: f64, time: f64) -> bool {
        let k = self.separation_at(s, a, b, tau);
        let inverse = 1.0 / (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
        let n = [k[0] * inverse, k[1] * inverse, k[2] * inverse];
        let (va, vb) = (s.velocity(a), s.velocity(b));
        let g = [va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]];
        let law = self.law_at(
            self.pair_law,
            time,
            s.last_collision[a],
            s.last_collision[b],
        );
        if law.is_smooth() {
            let approach = g[0] * n[0] + g[1] * n[1] + g[2] * n[2];
            if approach >= 0.0 {
                return false;
            }
            let j = -0.5 * (1.0 + law.restitution) * approach;
            shift(s, a, [j * n[0], j * n[1], j * n[2]], tau);
            shift(s, b, [-j * n[0], -j * n[1], -j * n[2]], tau);
        } else {
            let (wa, wb) = (s.spin(a), s.spin(b));
            let spins = [wa[0] + wb[0], wa[1] + wb[1], wa[2] + wb[2]];
            let radius = self.properties.radius();
            let Some(j) = frictional_impulse::<Solid>(n, g, spins, radius, Partner::Sphere, &law)
            else {
                return false;
            };
            let l = j.linear;
            shift(s, a, l, tau);
            shift(s, b, [-l[0], -l[1], -l[2]], tau);
            spin(s, a, j.spin);
            spin(s, b, j.spin);
        }
        s.last_collision[a] = time;
        s.last_collision[b] = time;
        if self.sleep.any() {
            self.sleep.disturbed(s.id[a] as usize);
            self.sleep.disturbed(s.id[b] as usize);
        }
        true
    }

    /// Resolves sphere `a` against wall `wall` at `tau`; false if not moving in.
    fn resolve_wall(
        &mut self,
        s: &mut Spheres,
        a: usize,
        wall: u32,
        tau: f64,
        time: f64,
        stats: &mut Stats3,
    ) -> bool {
        let n = self.wall_normal(s, a, wall, tau);
        // Relative to the wall (the side walls may slide along the axis).
        let mut v = s.velocity(a);
        v[1] -= wall_axial_velocity(wall, self.settings.wall_velocity);
        let normal_velocity = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
        if normal_velocity >= 0.0 {
            return false;
        }
        let law = self.law_at(self.wall_law, time, s.last_collision[a], f64::MIN);
        let dv = if law.is_smooth() {
            let j = -(1.0 + law.restitution) * normal_velocity;
            [j * n[0], j * n[1], j * n[2]]
        } else {
            let radius = self.properties.radius();
            let Some(j) = frictional_impulse::<Solid>(n, v, s.spin(a), radius, Partner::Wall, &law)
            else {
                return false;
            };
            spin(s, a, j.spin);
            j.linear
        };
        shift(s, a, dv, tau);
        if wall == FLOOR || wall == LID {
            stats.floor_axial += if wall == FLOOR { dv[1] } else { 0.0 };
        } else {
            stats.side_wall_axial += dv[1];
        }
        s.last_collision[a] = time;
        if self.sleep.any() {
            self.sleep.disturbed(s.id[a] as usize);
        }
        true
    }

    /// After a pair collision at `tau`, the walls `a` now meets before the end of the
    /// sub-step, in time order (a sphere in a corner can meet two); returns how many.
    fn walls_after_pair(
        &mut self,
        s: &mut Spheres,
        a: usize,
        tau: f64,
        h: f64,
        start: f64,
        stats: &mut Stats3,
    ) -> u64 {
        let r = self.properties.radius();
        let mut count = 0;
        let mut now = tau;
        for _ in 0..3 {
            let (x, z) = (s.x[a] + s.vx[a] * now, s.z[a] + s.vz[a] * now);
            let mut first: Option<(u32, f64)> = None;
            let mut earliest = |wall: u32, t: f64| {
                if first.is_none_or(|(_, f)| t < f) {
                    first = Some((wall, t));
                }
            };
            self.pipe
                .side_contacts(r, (x, z), (s.vx[a], s.vz[a]), h - now, &mut earliest);
            if !self.pipe.is_periodic() {
                let y = s.y[a] + s.vy[a] * now;
                for (wall, t) in axial_contacts(&self.pipe, r, y, s.vy[a], h - now) {
                    earliest(wall, t);
                }
            }
            let Some((wall, t)) = first else {
                break;
            };
            now += t;
            if !self.resolve_wall(s, a, wall, now, start + now, stats) {
                break;
            }
            count += 1;
        }
        count
    }

    /// Inward normal of `wall` at sphere `a`'s position at `tau`.
    fn wall_normal(&self, s: &Spheres, a: usize, wall: u32, tau: f64) -> [f64; 3] {
        match wall {
            FLOOR => [0.0, 1.0, 0.0],
            LID => [0.0, -1.0, 0.0],
            _ => {
                let (x, z) = (s.x[a] + s.vx[a] * tau, s.z[a] + s.vz[a] * tau);
                let (nx, nz) = self.pipe.side_normal(wall, x, z);
                [nx, 0.0, nz]
            }
        }
    }

    /// Smooth and elastic within t_c of either partner's last collision (TC model).
    #[inline]
    fn law_at(&self, law: ContactLaw, time: f64, last_a: f64, last_b: f64) -> ContactLaw {
        let t_c = self.settings.contact_time;
        if time - last_a < t_c || time - last_b < t_c {
            ContactLaw::smooth(1.0)
        } else {
            law
        }
    }

    /// Pushes the pairs found overlapping apart to contact along their line of centres,
    /// half each, bottom layer of the list's cells first (then by slots), and keeps
    /// the centres inside the walls; positions only. Returns how many were pushed.
    fn separate_overlaps(&mut self, s: &mut Spheres) -> u64 {
        if self.sleep.any() {
            // Sleepers stay where they fell asleep; their pairs are not pushed.
            let sleep = &self.sleep;
            let asleep = |k: u32| sleep.is_asleep(s.id[k as usize] as usize);
            (self.overlapping).retain(|&(a, b)| !(asleep(a) && asleep(b)));
        }
        if self.overlapping.is_empty() {
            return 0;
        }
        let pipe = self.pipe;
        let layer = self.properties.diameter;
        // By the layer of the lower sphere, then by ids (the slots move).
        let key = |(a, b): (u32, u32)| {
            let (a, b) = (a as usize, b as usize);
            let layer = (s.y[a].min(s.y[b]) / layer) as u64;
            (layer, s.id[a].min(s.id[b]), s.id[a].max(s.id[b]))
        };
        sort_pairs(&mut self.overlapping, &mut self.sorts, key);
        let d = self.properties.diameter;
        let r = self.properties.radius();
        let mut pushed = 0;
        for &(a, b) in &self.overlapping {
            let (a, b) = (a as usize, b as usize);
            let k = [
                s.x[a] - s.x[b],
                pipe.nearest_image(s.y[a] - s.y[b]),
                s.z[a] - s.z[b],
            ];
            let distance = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
            if distance >= d || distance == 0.0 {
                continue;
            }
            let half = 0.5 * (d - distance) / distance;
            let push = [k[0] * half, k[1] * half, k[2] * half];
            for (slot, sign) in [(a, 1.0), (b, -1.0)] {
                let (x, z) =
                    pipe.keep_inside(r, s.x[slot] + sign * push[0], s.z[slot] + sign * push[2]);
                s.x[slot] = x;
                s.z[slot] = z;
                s.y[slot] += sign * push[1];
                if !pipe.is_periodic() {
                    s.y[slot] = s.y[slot].clamp(r, pipe.height - r);
                }
            }
            pushed += 1;
        }
        pushed
    }

    /// Virtual start state -> the state at the end of the sub-step; `y` wraps; the
    /// used marks are cleared. In the same pass: each sphere's displacement since the
    /// neighbour list's build (for [`NeighbourList::holds`]) and the mean velocity. A
    /// centre that a push put on a wall while it still moved in ends beyond it by its
    /// flight: it is put back on the wall (its velocity is left for the next
    /// sub-step's wall contact at time 0). Returns how many.
    fn drift(&mut self, s: &mut Spheres, h: f64) -> u64 {
        let n = s.len();
        let flight = Flight {
            pipe: self.pipe,
            r: self.properties.radius(),
            h,
        };
        let ([x0, y0, z0], u) = self.neighbours.reference();
        let tasks: Vec<FlightBlock<'_>> = (s.x[..n].chunks_mut(BLOCK))
            .zip(s.y[..n].chunks_mut(BLOCK))
            .zip(s.z[..n].chunks_mut(BLOCK))
            .zip(s.vx[..n].chunks(BLOCK))
            .zip(s.vy[..n].chunks(BLOCK))
            .zip(s.vz[..n].chunks(BLOCK))
            .zip(x0[..n].chunks(BLOCK))
            .zip(y0[..n].chunks(BLOCK))
            .zip(z0[..n].chunks(BLOCK))
            .map(
                |((((((((x, y), z), vx), vy), vz), x0), y0), z0)| FlightBlock {
                    position: [x, y, z],
                    velocity: [vx, vy, vz],
                    built_at: [x0, y0, z0],
                },
            )
            .collect();
        let sums = &mut self.flight_sums;
        self.threads
            .map_in_order(tasks, |block| flight.block(block, u), sums);
        // The blocks' sums added in block order: the same for any thread count.
        let (mut corrected, mut largest, mut sum) = (0, 0.0f64, [0.0; 3]);
        for b in sums.iter() {
            corrected += b.corrected;
            largest = larger(largest, b.largest);
            for (total, part) in sum.iter_mut().zip(b.sum) {
                *total += part;
            }
        }
        let mean = sum.map(|v| v / n.max(1) as f64);
        self.mean_velocity = mean;
        self.neighbours.track(largest.sqrt(), mean, h);
        self.used.iter_mut().for_each(|u| *u = false);
        corrected
    }
}

/// The straight flight of a sub-step `h` for spheres of radius `r` in `pipe`.
#[derive(Debug, Clone, Copy)]
struct Flight {
    pipe: Pipe3,
    r: f64,
    h: f64,
}

/// A block of [`BLOCK`] slots for the flight: positions to move, their velocities and
/// their positions at the neighbour list's build.
struct FlightBlock<'s> {
    position: [&'s mut [f64]; 3],
    velocity: [&'s [f64]; 3],
    built_at: [&'s [f64]; 3],
}

/// What a block's flight sums: the centres put back inside, the largest squared
/// displacement since the list's build beyond the common shift, and the velocities.
#[derive(Debug, Clone, Copy, Default)]
struct FlightSums {
    corrected: u64,
    largest: f64,
    sum: [f64; 3],
}

impl Flight {
    /// [`Stepper3::drift`] of one block, `u` the list's common shift.
    fn block(self, b: FlightBlock<'_>, u: [f64; 3]) -> FlightSums {
        let (pipe, r, h) = (self.pipe, self.r, self.h);
        let (low, high) = (r, pipe.height - r);
        let [x, y, z] = b.position;
        let n = x.len();
        let (y, z) = (&mut y[..n], &mut z[..n]);
        let [vx, vy, vz] = b.velocity.map(|v| &v[..n]);
        let [x0, y0, z0] = b.built_at.map(|v| &v[..n]);
        let mut out = FlightSums::default();
        for k in 0..n {
            x[k] += vx[k] * h;
            z[k] += vz[k] * h;
            let moved = y[k] + vy[k] * h;
            y[k] = if pipe.is_periodic() {
                pipe.wrap_y(moved)
            } else if (low..=high).contains(&moved) {
                moved
            } else {
                out.corrected += 1;
                moved.clamp(low, high)
            };
            if !pipe.holds(r, x[k], z[k], 0.0) {
                (x[k], z[k]) = pipe.keep_inside(r, x[k], z[k]);
                out.corrected += 1;
            }
            let dx = x[k] - x0[k] - u[0];
            let dy = pipe.nearest_image(y[k] - y0[k] - u[1]);
            let dz = z[k] - z0[k] - u[2];
            out.largest = larger(out.largest, dx * dx + dy * dy + dz * dz);
            out.sum[0] += vx[k];
            out.sum[1] += vy[k];
            out.sum[2] += vz[k];
        }
        out
    }
}

/// The largest overlap / d_p, `(d - |r|) / d`, from the smallest `|r|^2` of an
/// overlapping pair (none: infinite).
fn overlap_of(closest2: f64, d: f64) -> f64 {
    if closest2.is_finite() {
        (d - closest2.sqrt()) / d
    } else {
        0.0
    }
}

/// `(|r|^2, w, r.w)` of a pair from its packed states, `r = r_a - r_b` (nearest image
/// along the axis), `w = v_a - v_b`.
#[inline(always)]
fn separation(pipe: &Pipe3, a: &[f64; 6], b: &[f64; 6]) -> (f64, [f64; 3], f64) {
    let r = [a[0] - b[0], pipe.nearest_image(a[1] - b[1]), a[2] - b[2]];
    let w = [a[3] - b[3], a[4] - b[4], a[5] - b[5]];
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    (r2, w, r[0] * w[0] + r[1] * w[1] + r[2] * w[2])
}

/// Contact time of an approaching pair (`r.w = rw < 0`) with `c = |r|^2 - d^2` and
/// `a = |w|^2`, if before `h`: the smaller root of `a t^2 + 2 rw t + c = 0`, taken as
/// `c / (-rw + sqrt(rw^2 - a c))` (no cancellation); negative for an overlapping pair
/// (its past contact).
#[inline]
fn pair_contact(c: f64, rw: f64, a: f64, h: f64) -> Option<f64> {
    if c > 0.0 && c + h * (2.0 * rw + a * h) > 0.0 && -rw >= a * h {
        // Still apart at the end of the sub-step, and the closest approach is later.
        return None;
    }
    let discriminant = rw * rw - a * c;
    if discriminant < 0.0 {
        return None;
    }
    let t = c / (-rw + discriminant.sqrt());
    (t <= h).then_some(t)
}

/// Contacts with the floor (`y = r`) and the lid (`y = H - r`) of a closed pipe within
/// `horizon`.
fn axial_contacts(
    pipe: &Pipe3,
    r: f64,
    y: f64,
    vy: f64,
    horizon: f64,
) -> impl Iterator<Item = (u32, f64)> {
    let floor = plane(y - r, -vy, horizon).map(|t| (FLOOR, t));
    let lid = plane(pipe.height - r - y, vy, horizon).map(|t| (LID, t));
    floor.into_iter().chain(lid)
}

#[inline]
fn plane(gap: f64, closing: f64, horizon: f64) -> Option<f64> {
    if closing <= 0.0 {
        None
    } else if gap <= 0.0 {
        Some(0.0)
    } else {
        (gap <= closing * horizon).then(|| gap / closing)
    }
}

/// Sphere `k` at rest: no velocity, no spin.
#[inline]
fn rest(s: &mut Spheres, k: usize) {
    (s.vx[k], s.vy[k], s.vz[k]) = (0.0, 0.0, 0.0);
    (s.wx[k], s.wy[k], s.wz[k]) = (0.0, 0.0, 0.0);
}

/// Velocity jump `dv` at `tau` in the virtual start state.
#[inline]
fn shift(s: &mut Spheres, k: usize, dv: [f64; 3], tau: f64) {
    s.vx[k] += dv[0];
    s.vy[k] += dv[1];
    s.vz[k] += dv[2];
    s.x[k] -= dv[0] * tau;
    s.y[k] -= dv[1] * tau;
    s.z[k] -= dv[2] * tau;
}

#[inline]
fn spin(s: &mut Spheres, k: usize, dw: [f64; 3]) {
    s.wx[k] += dw[0];
    s.wy[k] += dw[1];
    s.wz[k] += dw[2];
}

/// Puts the candidates in the order of their keys (time, then ids): their times with
/// their places are sorted (16 bytes an entry, one comparison of integers), the rare
/// runs of equal times by the whole keys, and the candidates then gathered in that
/// order; the same order as sorting the candidates themselves, at a third of its cost.
fn sort_candidates(candidates: &mut Vec<Candidate>, work: &mut SortWork) {
    let SortWork {
        order,
        order_scratch,
        gathered,
        ..
    } = work;
    order.clear();
    order.extend(
        candidates
            .iter()
            .enumerate()
            .map(|(k, c)| ((c.key >> 64) as u64, k as u32)),
    );
    crate::radix::sort_by_key(order, order_scratch, u64::BITS, |o| o.0);
    let mut start = 0;
    while start < order.len() {
        let time = order[start].0;
        let end = start + order[start..].iter().take_while(|o| o.0 == time).count();
        if end - start > 1 {
            order[start..end].sort_unstable_by_key(|o| candidates[o.1 as usize].key);
        }
        start = end;
    }
    gathered.clear();
    gathered.extend(order.iter().map(|o| candidates[o.1 as usize]));
    std::mem::swap(candidates, gathered);
}

/// The sorts' workspaces.
#[derive(Debug, Clone, Default)]
struct SortWork {
    order: Vec<(u64, u32)>,
    order_scratch: Vec<(u64, u32)>,
    gathered: Vec<Candidate>,
    pairs: Vec<(u64, u32, u32)>,
    pairs_scratch: Vec<(u64, u32, u32)>,
}

impl SortWork {
    fn bytes(&self) -> usize {
        (self.order.capacity() + self.order_scratch.capacity()) * 16
            + self.gathered.capacity() * std::mem::size_of::<Candidate>()
            + (self.pairs.capacity() + self.pairs_scratch.capacity()) * 16
    }
}

/// Puts `pairs` in the order of their keys `(layer, first id, second id)`, each key
/// made once, not at every comparison (in a resting bed nearly every contact
/// overlaps: half the step). The three fields are packed into one `u64` when they fit
/// (always but for tens of millions of spheres), which sorts in the same order as the
/// triple; otherwise the triples themselves are sorted.
fn sort_pairs(
    pairs: &mut [(u32, u32)],
    sorts: &mut SortWork,
    key: impl Fn((u32, u32)) -> (u64, u32, u32),
) {
    let (work, scratch) = (&mut sorts.pairs, &mut sorts.pairs_scratch);
    let (mut top_layer, mut top_id) = (0u64, 0u32);
    for &pair in pairs.iter() {
        let (layer, _, second) = key(pair);
        top_layer = top_layer.max(layer);
        top_id = top_id.max(second);
    }
    let id_bits = u32::BITS - top_id.leading_zeros();
    let layer_bits = u64::BITS - top_layer.leading_zeros();
    if layer_bits + 2 * id_bits > u64::BITS {
        pairs.sort_unstable_by_key(|&pair| key(pair));
        return;
    }
    work.clear();
    work.extend(pairs.iter().map(|&pair| {
        let (layer, first, second) = key(pair);
        // 2 id_bits = 64 only with every layer 0.
        let packed = layer.checked_shl(2 * id_bits).unwrap_or(0)
            | u64::from(first) << id_bits
            | u64::from(second);
        (packed, pair.0, pair.1)
    }));
    crate::radix::sort_by_key(work, scratch, layer_bits + 2 * id_bits, |w| w.0);
    for (pair, w) in pairs.iter_mut().zip(work.iter()) {
        *pair = (w.1, w.2);
    }
}
