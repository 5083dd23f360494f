//! One coupled time step of the 3-D pipe (issue 16): the stages of
//! [`crate::simulation`] on the 3-D grid, in the same order (docs/model.md §5.1, §10).
//!
//! 1. **voidage**: each sphere's volume split exactly over its cells
//!    ([`crate::coupling::voidage3d`]), relative to their open volume, floored at `eps_m`;
//! 2. **weights**: trilinear stencils to the u, w, v faces and the cells;
//! 3. **exchange**: `c_k = V_p beta(eps_k, |u - v_k|) / (1 - eps_k)` at the current slip,
//!    face sums `K_f`, `M_f`;
//! 4. **gas**: one step of [`GasSolver3`] with the implicit drag;
//! 5. **forces**: drag at the new gas velocity with the same weights (so the gas loses
//!    exactly what the spheres gain), the pressure force (the mean gradient `G` on
//!    `V_p`, and `p'` on each sphere's share of the cells' solid volume) and gravity, as
//!    accelerations;
//! 6. **spheres**: [`Stepper3`] with those accelerations.
//!
//! With `particle_substeps = k > 1`, stages 1-5 run at the first of every `k` steps with
//! the gas step `k dt`, and the spheres take the other steps under the forces of stage
//! 5 held (docs/model.md §5.2); when the collision step puts the storage in a new order,
//! the held forces follow their spheres.
//!
//! As in the slice ([`Coupling3`]): one-way, the gas is solved alone (voidage 1, no
//! source) and moves the spheres by the same stage 5; particles alone (granular DEM),
//! stages 1-5 are left out and the spheres fall under gravity in a periodic or closed
//! pipe; with no spheres, the gas alone.

use crate::coupling::drag::{DragLaw, PreparedDrag};
use crate::coupling::exchange3d::{GasFields3, MomentumExchange3};
use crate::coupling::interpolation3d::InterpolationWeights3;
use crate::coupling::voidage3d::Voidage3dCalculator;
use crate::coupling::CouplingError;
use crate::gas::{Drive, GasError, GasProperties, SolverSettings};
use crate::gas3d::{GasSolver3, GasState3, GasStepReport3, ParticleSource3};
use crate::grid3d::Grid3;
use crate::particles::ParticleProperties;
use crate::pipe3d::{Forcing3, Pipe3, Settings3, Spheres, Stats3, Stepper3, Stepper3State};

/// How the gas and the spheres of a 3-D run see each other (the slice's
/// `gas.coupling`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Coupling3 {
    /// Gas and spheres exchange momentum (Newton's third law).
    #[default]
    TwoWay,
    /// The gas moves the spheres but does not feel them: it is solved with voidage 1
    /// and no source.
    OneWay,
    /// The spheres alone under gravity (granular DEM); no gas is solved.
    ParticlesAlone,
}

/// What a coupled 3-D simulation is built from.
#[derive(Debug, Clone)]
pub struct Setup3 {
    /// Gas and spheres both ways, one way, or the spheres alone.
    pub coupling: Coupling3,
    /// Periodic along the axis or closed by a floor and a lid (the spheres alone only:
    /// the gas is periodic).
    pub axial: crate::particles::Axial,
    /// The gas grid; its shape, width and length are the pipe's.
    pub grid: Grid3,
    /// Gas properties (gravity along the axis and across, as the spheres').
    pub gas: GasProperties,
    /// How the periodic gas is driven.
    pub drive: Drive,
    /// Gas solver settings.
    pub solver: SolverSettings,
    /// The spheres' material.
    pub particles: ParticleProperties,
    /// The collision step's settings.
    pub collisions: Settings3,
    /// The drag law.
    pub drag: DragLaw,
    /// Minimum voidage eps_m \[-\].
    pub minimum_voidage: f64,
    /// Superficial gas velocity of the start [m/s].
    pub initial_superficial_velocity: f64,
    /// Particle steps per gas step, k >= 1.
    pub particle_substeps: u32,
}

/// Why a coupled 3-D step could not be made.
#[derive(Debug, thiserror::Error)]
pub enum Simulation3Error {
    /// The coupling refused its inputs.
    #[error(transparent)]
    Coupling(#[from] CouplingError),
    /// The gas solver failed.
    #[error("gas at t = {time} s: {source}")]
    Gas { time: f64, source: GasError },
    /// A saved state that does not fit the case.
    #[error("the saved state does not fit the case: {0}")]
    StateMismatch(String),
}

/// Everything a [`Simulation3`] carries from one step to the next: with the case it
/// was built from, enough to continue bit for bit (a checkpoint's simulation).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Simulation3State {
    /// The spheres, in their storage order.
    pub spheres: Spheres,
    /// The gas.
    pub gas: GasState3,
    /// The gas solver's response to a unit G, its next first guess.
    pub drive_response: Vec<f64>,
    /// Cell voidage of the last coupling step.
    pub cell_voidage: Vec<f64>,
    /// The collision step's neighbour list and common motion.
    pub stepper: Stepper3State,
    /// The spheres' accelerations, held between gas steps [m/s^2].
    pub acceleration: [Vec<f64>; 3],
    /// Time \[s\].
    pub time: f64,
    /// Particle steps taken.
    pub steps: u64,
    /// The last gas step's report and budget.
    pub last: Option<(GasStepReport3, AxialBudget3)>,
}

/// The axial forces of a coupled step \[N\]: on the gas and on the spheres.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct AxialBudget3 {
    /// Drag the spheres felt (sum of `F_drag,y`).
    pub particle_drag: f64,
    /// The axial pressure force on the spheres, summed (the mean gradient `G` on `N V_p`
    /// included).
    pub particle_pressure: f64,
    /// The spheres' weight along the axis.
    pub particle_gravity: f64,
    /// The forces on the gas.
    pub gas: crate::gas3d::AxialForces3,
}

/// A coupled 3-D gas-sphere simulation.
pub struct Simulation3 {
    coupling: Coupling3,
    pipe: Pipe3,
    properties: ParticleProperties,
    gravity: [f64; 3],
    /// `-rho_g g_x`: the gas's pressure gradient across where it rests [Pa/m].
    hydrostatic_x: f64,
    solver: GasSolver3,
    state: GasState3,
    source: ParticleSource3,
    voidage: Voidage3dCalculator,
    cell_voidage: Vec<f64>,
    weights: InterpolationWeights3,
    exchange: MomentumExchange3,
    drag: PreparedDrag,
    spheres: Spheres,
    stepper: Stepper3,
    /// `p'` gradients on the x-, y- and z-faces [Pa/m].
    gradient: [Vec<f64>; 3],
    /// The `p'` gradients the solid in each cell feels, per axis [Pa/m].
    cell_gradient: [Vec<f64>; 3],
    drag_force: Vec<[f64; 3]>,
    acceleration: [Vec<f64>; 3],
    /// Reordering workspace.
    scratch: Vec<f64>,
    time: f64,
    /// Particle steps taken.
    steps: u64,
    particle_substeps: u32,
    /// The last gas step's report and the budget of its forces (held over the k steps).
    last: Option<(GasStepReport3, AxialBudget3)>,
    /// Voidage 1 in every cell: what the gas sees one-way.
    unit_voidage: Vec<f64>,
}

impl Simulation3 {
    /// The gas at rest but for its start velocity, the spheres as given.
    pub fn new(setup: &Setup3, spheres: Spheres) -> Result<Simulation3, Simulation3Error> {
        let grid = setup.grid.clone();
        let pipe = Pipe3 {
            shape: grid.shape,
            width: grid.width,
            height: grid.height,
            axial: setup.axial,
        };
        let mut voidage =
            Voidage3dCalculator::new(&grid, setup.particles.diameter, setup.minimum_voidage)?;
        let unit_voidage = vec![1.0; grid.cell_count()];
        let mut cell_voidage = unit_voidage.clone();
        if setup.coupling != Coupling3::ParticlesAlone {
            voidage.update(&grid, &spheres.x, &spheres.y, &spheres.z, &mut cell_voidage);
        }
        let gas_voidage = match setup.coupling {
            Coupling3::TwoWay => &cell_voidage,
            Coupling3::OneWay | Coupling3::ParticlesAlone => &unit_voidage,
        };
        let mut solver = GasSolver3::new(grid.clone(), setup.gas, setup.drive, setup.solver);
        let state = solver
            .initial_state(gas_voidage, setup.initial_superficial_velocity)
            .map_err(|source| Simulation3Error::Gas { time: 0.0, source })?;
        let n = spheres.len();
        let d = setup.particles.diameter;
        Ok(Simulation3 {
            coupling: setup.coupling,
            pipe,
            properties: setup.particles,
            gravity: [-setup.gas.cross_gravity, -setup.gas.gravity, 0.0],
            hydrostatic_x: -setup.gas.density * setup.gas.cross_gravity,
            source: ParticleSource3::none(&grid),
            exchange: MomentumExchange3::new(&grid),
            gradient: [
                vec![0.0; grid.x_face_count()],
                vec![0.0; grid.y_face_count()],
                vec![0.0; grid.z_face_count()],
            ],
            cell_gradient: [
                vec![0.0; grid.cell_count()],
                vec![0.0; grid.cell_count()],
                vec![0.0; grid.cell_count()],
            ],
            drag: PreparedDrag::new(setup.drag, d, setup.gas.density, setup.gas.viscosity),
            stepper: Stepper3::new(pipe, setup.particles, setup.collisions),
            solver,
            state,
            voidage,
            cell_voidage,
            weights: InterpolationWeights3::default(),
            spheres,
            drag_force: vec![[0.0; 3]; n],
            acceleration: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            scratch: Vec::new(),
            time: 0.0,
            steps: 0,
            particle_substeps: setup.particle_substeps.max(1),
            last: None,
            unit_voidage,
        })
    }

    /// Lets the particle step's stages run side by side on `threads` (the same
    /// numbers to the bit on any count; the gas and the coupling run on one).
    pub fn set_threads(&mut self, threads: crate::parallel::Threads) {
        self.stepper.set_threads(threads);
    }

    /// The state to continue from ([`Self::restore`]).
    pub fn state(&self) -> Simulation3State {
        Simulation3State {
            spheres: self.spheres.clone(),
            gas: self.state.clone(),
            drive_response: self.solver.drive_response().to_vec(),
            cell_voidage: self.cell_voidage.clone(),
            stepper: self.stepper.state(),
            acceleration: self.acceleration.clone(),
            time: self.time,
            steps: self.steps,
            last: self.last,
        }
    }

    /// The simulation of `setup` continued from `saved`; refuses a state whose sizes do
    /// not fit the setup's grid.
    pub fn restore(
        setup: &Setup3,
        saved: Simulation3State,
    ) -> Result<Simulation3, Simulation3Error> {
        let grid = &setup.grid;
        let n = saved.spheres.len();
        let sizes = [
            ("u", saved.gas.u.len(), grid.x_face_count()),
            ("w", saved.gas.w.len(), grid.z_face_count()),
            ("v", saved.gas.v.len(), grid.y_face_count()),
            ("p'", saved.gas.pressure.len(), grid.cell_count()),
            (
                "drive response",
                saved.drive_response.len(),
                grid.y_face_count(),
            ),
            ("gas voidage", saved.gas.voidage.len(), grid.cell_count()),
            ("cell voidage", saved.cell_voidage.len(), grid.cell_count()),
            ("a_x", saved.acceleration[0].len(), n),
            ("a_y", saved.acceleration[1].len(), n),
            ("a_z", saved.acceleration[2].len(), n),
        ];
        if let Some((what, found, expected)) = sizes.iter().find(|(_, f, e)| f != e) {
            return Err(Simulation3Error::StateMismatch(format!(
                "{what} has {found} values, the case needs {expected}"
            )));
        }
        let mut sim = Simulation3::new(setup, saved.spheres)?;
        sim.state = saved.gas;
        sim.solver.restore_drive_response(&saved.drive_response);
        sim.cell_voidage = saved.cell_voidage;
        sim.stepper.restore(saved.stepper);
        sim.acceleration = saved.acceleration;
        sim.time = saved.time;
        sim.steps = saved.steps;
        sim.last = saved.last;
        Ok(sim)
    }

    /// Particle steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The spheres.
    pub fn spheres(&self) -> &Spheres {
        &self.spheres
    }

    /// The gas.
    pub fn gas(&self) -> &GasState3 {
        &self.state
    }

    /// The gas solver (its averages and forces).
    pub fn gas_solver(&self) -> &GasSolver3 {
        &self.solver
    }

    /// Cell voidage of the last step.
    pub fn cell_voidage(&self) -> &[f64] {
        &self.cell_voidage
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The accelerations the spheres take from the last gas step (held over the `k`
    /// particle steps), per slot [m/s^2].
    pub fn held_accelerations(&self) -> [&[f64]; 3] {
        let [x, y, z] = &self.acceleration;
        [x, y, z]
    }

    /// Sphere diameter d_p \[m\].
    pub fn diameter(&self) -> f64 {
        self.properties.diameter
    }

    /// The pipe the spheres move in.
    pub fn pipe(&self) -> &Pipe3 {
        &self.pipe
    }

    /// One coupled step of `dt` \[s\]; returns the gas report, the collision statistics
    /// and the axial budget. With the spheres alone the report is all NaN (no gas) and
    /// the budget holds only their weight.
    pub fn step(
        &mut self,
        dt: f64,
    ) -> Result<(GasStepReport3, Stats3, AxialBudget3), Simulation3Error> {
        if self.coupling == Coupling3::ParticlesAlone {
            return Ok(self.step_particles_alone(dt));
        }
        let k = self.particle_substeps;
        let coupled = match self.last {
            Some(last) if !self.steps.is_multiple_of(k as u64) => last,
            _ => self.couple(dt * k as f64)?,
        };
        self.last = Some(coupled);
        let forcing = Forcing3::PerParticle {
            ax: &self.acceleration[0],
            ay: &self.acceleration[1],
            az: &self.acceleration[2],
        };
        let stats = self.stepper.step(&mut self.spheres, forcing, dt, self.time);
        if stats.reordered && k > 1 {
            // The held forces follow their spheres into the new slots.
            let order = self.stepper.permutation();
            for a in &mut self.acceleration {
                self.scratch.clear();
                self.scratch.extend(order.iter().map(|&m| a[m as usize]));
                std::mem::swap(a, &mut self.scratch);
            }
        }
        self.time += dt;
        self.steps += 1;
        Ok((coupled.0, stats, coupled.1))
    }

    /// A step of the spheres alone under gravity.
    fn step_particles_alone(&mut self, dt: f64) -> (GasStepReport3, Stats3, AxialBudget3) {
        let forcing = Forcing3::Uniform(self.gravity);
        let stats = self.stepper.step(&mut self.spheres, forcing, dt, self.time);
        self.time += dt;
        self.steps += 1;
        let nan = f64::NAN;
        let report = GasStepReport3 {
            outer_iterations: 0,
            linear_iterations: 0,
            mass_residual: nan,
            superficial_velocity: nan,
            mean_axial_velocity: nan,
            driving_gradient: nan,
            removed_imbalance: nan,
            deferred_faces: 0,
        };
        let budget = AxialBudget3 {
            particle_gravity: self.spheres.len() as f64 * self.properties.mass() * self.gravity[1],
            ..AxialBudget3::default()
        };
        (report, stats, budget)
    }

    /// Whether a gas is solved (not the spheres alone).
    pub fn gas_is_solved(&self) -> bool {
        self.coupling != Coupling3::ParticlesAlone
    }

    /// Stages 1-5 over the gas step `dt` \[s\]: voidage, weights, exchange, gas, the
    /// spheres' accelerations; the gas report and the budget. One-way, the gas takes
    /// voidage 1 and no source; the spheres the same forces.
    fn couple(&mut self, dt: f64) -> Result<(GasStepReport3, AxialBudget3), Simulation3Error> {
        // The grid is the solver's; borrowed field by field (no copy in the time loop).
        let grid = self.solver.grid();
        let s = &self.spheres;
        self.voidage
            .update(grid, &s.x, &s.y, &s.z, &mut self.cell_voidage);
        self.weights.update(grid, &s.x, &s.y, &s.z);
        let volume = self.properties.volume();
        let law = self.drag;
        let fields = GasFields3 {
            u: &self.state.u,
            w: &self.state.w,
            v: &self.state.v,
            voidage: &self.cell_voidage,
        };
        let velocity = (&s.vx[..], &s.vy[..], &s.vz[..]);
        self.exchange
            .accumulate_at_slip(&self.weights, fields, velocity, |eps, slip| {
                volume * law.beta_over_solids(eps, slip)
            });
        let (gas_voidage, source) = if self.coupling == Coupling3::TwoWay {
            self.fill_source();
            (&self.cell_voidage, &self.source)
        } else {
            (&self.unit_voidage, &self.source)
        };
        let report = self
            .solver
            .step(&mut self.state, gas_voidage, source, dt)
            .map_err(|source| Simulation3Error::Gas {
                time: self.time,
                source,
            })?;
        let budget = self.particle_forces();
        let gas = self.solver.axial_forces(&self.state, &self.source);
        Ok((report, AxialBudget3 { gas, ..budget }))
    }

    fn fill_source(&mut self) {
        let open = self.solver.grid().total_open_volume();
        let e = &self.exchange;
        let src = &mut self.source;
        src.x_face_coefficient
            .copy_from_slice(&e.x_faces.coefficient);
        src.x_face_momentum.copy_from_slice(&e.x_faces.momentum);
        src.z_face_coefficient
            .copy_from_slice(&e.z_faces.coefficient);
        src.z_face_momentum.copy_from_slice(&e.z_faces.momentum);
        src.y_face_coefficient
            .copy_from_slice(&e.y_faces.coefficient);
        src.y_face_momentum.copy_from_slice(&e.y_faces.momentum);
        src.solids_superficial_velocity =
            self.spheres.vy.iter().sum::<f64>() * self.properties.volume() / open;
    }

    /// Stage 5: each sphere's acceleration from drag, pressure gradient and gravity;
    /// their axial sums.
    ///
    /// The pressure force on sphere `k` is `-sum_c V_kc q_c + V_p G e_y`: `V_kc` its
    /// volume in cell `c` (the split of stage 1) and `q_c` the gradient of `p'` at the
    /// cell ([`solid_pressure_gradients`]). So the spheres in a cell take the `p'` force
    /// on the solid part `(1 - eps_f) V_f` of each face's control volume, as the gas
    /// takes it on `eps_f V_f`: along each periodic column the two together telescope to
    /// zero, and the axial balance holds to round-off (docs/model.md §10.4).
    fn particle_forces(&mut self) -> AxialBudget3 {
        let grid = self.solver.grid();
        face_pressure_gradients(grid, &self.state, self.hydrostatic_x, &mut self.gradient);
        solid_pressure_gradients(
            grid,
            &self.gradient,
            &self.cell_voidage,
            self.voidage.solid_volume(),
            &mut self.cell_gradient,
        );
        let s = &self.spheres;
        let fields = GasFields3 {
            u: &self.state.u,
            w: &self.state.w,
            v: &self.state.v,
            voidage: &self.cell_voidage,
        };
        self.drag_force.resize(s.len(), [0.0; 3]);
        let velocity = (&s.vx[..], &s.vy[..], &s.vz[..]);
        self.exchange
            .drag(&self.weights, fields, velocity, &mut self.drag_force);
        let (volume, mass) = (self.properties.volume(), self.properties.mass());
        let driving = volume * self.state.driving_gradient;
        let mut budget = AxialBudget3::default();
        let [qx, qy, qz] = &self.cell_gradient;
        for (k, shares) in self.voidage.shares().iter().enumerate() {
            let mut pressure = [0.0, driving, 0.0];
            for (&c, &v) in shares.cells.iter().zip(&shares.volumes) {
                if v != 0.0 {
                    pressure[0] -= v * qx[c];
                    pressure[1] -= v * qy[c];
                    pressure[2] -= v * qz[c];
                }
            }
            let f = self.drag_force[k];
            for axis in 0..3 {
                self.acceleration[axis][k] = (f[axis] + pressure[axis]) / mass + self.gravity[axis];
            }
            budget.particle_drag += f[1];
            budget.particle_pressure += pressure[1];
        }
        budget.particle_gravity = s.len() as f64 * mass * self.gravity[1];
        budget
    }
}

/// Gradients of `p'` at the faces [Pa/m]: `dp'/dx` on the x-faces, `dp'/dy` on the
/// y-faces (the mean gradient `-G` apart), `dp'/dz` on the z-faces. On a wall face, or a
/// face next to a blocked cell, the gas is at rest: the hydrostatic gradient across
/// (`-rho_g g_x` on x-faces, 0 on z-faces), 0 along the axis.
fn face_pressure_gradients(
    grid: &Grid3,
    state: &GasState3,
    hydrostatic_x: f64,
    out: &mut [Vec<f64>; 3],
) {
    let p = &state.pressure;
    let (nx, nz, ny) = (grid.nx, grid.nz, grid.ny);
    let blocked = |i: usize, k: usize| grid.is_blocked(grid.cell(i, k, 0));
    let [gx, gy, gz] = out;
    for j in 0..ny {
        for k in 0..nz {
            for i in 0..=nx {
                let face = grid.x_face(i, k, j);
                gx[face] = if i == 0 || i == nx || blocked(i - 1, k) || blocked(i, k) {
                    hydrostatic_x
                } else {
                    (p[grid.cell(i, k, j)] - p[grid.cell(i - 1, k, j)]) / grid.dx
                };
            }
        }
        for k in 0..=nz {
            for i in 0..nx {
                let face = grid.z_face(i, k, j);
                gz[face] = if k == 0 || k == nz || blocked(i, k - 1) || blocked(i, k) {
                    0.0
                } else {
                    (p[grid.cell(i, k, j)] - p[grid.cell(i, k - 1, j)]) / grid.dz
                };
            }
        }
        let js = grid.south(j);
        for k in 0..nz {
            for i in 0..nx {
                let (n, s) = (grid.cell(i, k, j), grid.cell(i, k, js));
                gy[grid.y_face(i, k, j)] = if blocked(i, k) {
                    0.0
                } else {
                    (p[n] - p[s]) / grid.dy
                };
            }
        }
    }
}

/// The `p'` gradient the solid in each cell feels, `q_c = s_c (g_low + g_high) / 2` on
/// each axis: the mean of the cell's two face gradients, scaled by `s_c = (1 - eps_c)
/// V_open / V_solid` (1 but where `eps` is floored at `eps_m`, 0 in blocked cells).
///
/// Summed over the spheres, `sum_c V_solid,c q_c = sum_f (1 - eps_f) V_f g_f` with the
/// gas's face voidage `eps_f = (eps_low + eps_high) / 2`: the solid complement of the
/// gas's `eps_f V_f g_f` on every face along the axis.
fn solid_pressure_gradients(
    grid: &Grid3,
    face: &[Vec<f64>; 3],
    voidage: &[f64],
    solid_volume: &[f64],
    out: &mut [Vec<f64>; 3],
) {
    let [gx, gy, gz] = face;
    let [qx, qy, qz] = out;
    for j in 0..grid.ny {
        let jn = grid.north(j);
        for k in 0..grid.nz {
            for i in 0..grid.nx {
                let c = grid.cell(i, k, j);
                let solid = solid_volume[c];
                let scale = if grid.is_blocked(c) || solid == 0.0 {
                    0.0
                } else {
                    (1.0 - voidage[c]) * grid.open_volume(c) / solid
                };
                let half = 0.5 * scale;
                qx[c] = half * (gx[grid.x_face(i, k, j)] + gx[grid.x_face(i + 1, k, j)]);
                qz[c] = half * (gz[grid.z_face(i, k, j)] + gz[grid.z_face(i, k + 1, j)]);
                qy[c] = half * (gy[grid.y_face(i, k, j)] + gy[grid.y_face(i, k, jn)]);
            }
        }
    }
}
