//! ParaView files read back by an independent reader: VTK itself (Python's `vtk`
//! package, pinned in tests/requirements.txt) through tests/vtk_read.py, which prints
//! what VTK's XML readers found as JSON. Values must come back bit for bit (the arrays
//! are base64 binary), positions must sit where the grid says, and the `.pvd` must list
//! every file with its time.

use std::path::{Path, PathBuf};
use std::process::Command;

use plugflow::grid::Grid;
use plugflow::output::vtk::{
    read_pvd, read_spheres_vtp, write_gas_vtr, write_particles_vtp, write_spheres_vtp, GasFields,
    ParticleFrame, PvdCollection, SphereFrame,
};
use serde_json::Value;

/// A fresh folder for one test.
fn folder(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("plugflow-output-vtk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs tests/vtk_read.py on `files`; fails loudly if python3 or vtk is missing.
fn vtk_read(files: &[&Path]) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/vtk_read.py");
    let output = Command::new("python3")
        .arg(script)
        .args(files)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "could not run python3 ({e}): the VTK tests need python3 with the vtk package \
             (python3 -m pip install -r tests/requirements.txt)"
            )
        });
    assert!(
        output.status.success(),
        "tests/vtk_read.py failed ({}): {}\n(the VTK tests need python3 with the vtk package: \
         python3 -m pip install -r tests/requirements.txt)",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
    let all: Value = serde_json::from_slice(&output.stdout).expect("vtk_read.py prints JSON");
    assert_eq!(all.as_object().unwrap().len(), files.len());
    all
}

fn read_one(file: &Path) -> Value {
    vtk_read(&[file])[file.to_str().unwrap()].clone()
}

/// A JSON number, or the strings vtk_read.py uses for non-finite values.
fn float(value: &Value) -> f64 {
    match value {
        Value::String(s) if s == "nan" => f64::NAN,
        Value::String(s) if s == "inf" => f64::INFINITY,
        Value::String(s) if s == "-inf" => f64::NEG_INFINITY,
        other => other
            .as_f64()
            .unwrap_or_else(|| panic!("not a number: {other}")),
    }
}

fn floats(value: &Value) -> Vec<f64> {
    value.as_array().unwrap().iter().map(float).collect()
}

/// Array `name` of `data` ("point_data" or "cell_data"): its values, checking its
/// number of components.
fn array(description: &Value, data: &str, name: &str, components: u64) -> Vec<f64> {
    let entry = &description[data][name];
    assert_eq!(
        entry["components"].as_u64(),
        Some(components),
        "{data} {name}: {entry}"
    );
    floats(&entry["values"])
}

fn array_names(description: &Value, data: &str) -> Vec<String> {
    let mut names: Vec<String> = description[data]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    names.sort();
    names
}

/// Same bits, so NaN equals NaN and -0.0 differs from 0.0.
fn assert_same_bits(actual: &[f64], expected: &[f64], what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: lengths");
    for (k, (a, e)) in actual.iter().zip(expected).enumerate() {
        assert!(
            a.to_bits() == e.to_bits(),
            "{what}[{k}]: read {a:e}, wrote {e:e}"
        );
    }
}

#[test]
fn particles_vtp_reads_back_with_one_vertex_per_particle_and_exact_values() {
    let dir = folder("particles");
    let path = dir.join("particles.vtp");
    // Values chosen to be hard for a text round trip: thirds, tiny, negative zero,
    // the largest id VTK's Int64 can hold, NaN and both infinities.
    let x = [0.0015, 0.03, 1.0 / 3.0 * 0.06];
    let y = [0.0, 0.899_999_999_999_999_9, 0.45];
    let vx = [-0.0, 1.234_567_890_123_456_7e-300, f64::NAN];
    let vy = [2.8, f64::NEG_INFINITY, f64::INFINITY];
    let omega = [-633.333_333_333_333_4, 0.0, f64::MIN_POSITIVE];
    let diameter = [0.003, 0.003, 0.0029];
    let id = [0_u64, 41, i64::MAX as u64];
    let frame = ParticleFrame {
        x: &x,
        y: &y,
        vx: &vx,
        vy: &vy,
        omega: &omega,
        diameter: &diameter,
        id: &id,
    };
    write_particles_vtp(&path, &frame).unwrap();

    let read = read_one(&path);
    assert_eq!(read["number_of_points"], 3);
    assert_eq!(read["number_of_cells"], 3);
    assert_eq!(read["cell_types"], serde_json::json!([1]), "VTK_VERTEX = 1");
    assert_eq!(
        array_names(&read, "point_data"),
        ["angular_velocity", "diameter", "id", "velocity"]
    );
    assert_eq!(array_names(&read, "cell_data"), Vec::<String>::new());

    let points: Vec<f64> = read["points"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(floats)
        .collect();
    assert_same_bits(
        &points,
        &[x[0], y[0], 0.0, x[1], y[1], 0.0, x[2], y[2], 0.0],
        "points",
    );
    let velocity = array(&read, "point_data", "velocity", 3);
    assert_same_bits(
        &velocity,
        &[vx[0], vy[0], 0.0, vx[1], vy[1], 0.0, vx[2], vy[2], 0.0],
        "velocity",
    );
    assert_same_bits(
        &array(&read, "point_data", "angular_velocity", 3),
        &[0.0, 0.0, omega[0], 0.0, 0.0, omega[1], 0.0, 0.0, omega[2]],
        "angular_velocity",
    );
    assert_same_bits(
        &array(&read, "point_data", "diameter", 1),
        &diameter,
        "diameter",
    );
    let ids: Vec<u64> = read["point_data"]["id"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(ids, id);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn spheres_vtp_reads_back_with_their_3d_vectors_exactly() {
    let dir = folder("spheres");
    let path = dir.join("spheres.vtp");
    let position = [
        [0.0015, 0.1, 0.059],
        [0.03, 0.899_999_999_999_999_9, 1.0 / 3.0 * 0.06],
    ];
    let velocity = [
        [-0.0, 2.8, 1.234_567_890_123_456_7e-300],
        [f64::NAN, f64::NEG_INFINITY, 0.5],
    ];
    let spin = [
        [-633.333_333_333_333_4, 12.0, f64::MIN_POSITIVE],
        [0.0, -1.0, 1e300],
    ];
    let (diameter, id) = ([0.003, 0.0029], [7_u64, i64::MAX as u64]);
    let frame = SphereFrame {
        position: &position,
        velocity: &velocity,
        spin: &spin,
        diameter: &diameter,
        id: &id,
    };
    write_spheres_vtp(&path, &frame).unwrap();
    let read = read_one(&path);
    assert_eq!(read["number_of_points"], 2);
    assert_eq!(read["number_of_cells"], 2);
    let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
    let points: Vec<f64> = read["points"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(floats)
        .collect();
    assert_same_bits(&points, &flat(&position), "points");
    assert_same_bits(
        &array(&read, "point_data", "velocity", 3),
        &flat(&velocity),
        "velocity",
    );
    assert_same_bits(
        &array(&read, "point_data", "angular_velocity", 3),
        &flat(&spin),
        "angular_velocity",
    );
    // plugflow's own reader (for `plot` of a 3-D run) gives the same bits.
    let own = read_spheres_vtp(&path).unwrap();
    assert_same_bits(&flat(&own.position), &flat(&position), "own points");
    assert_same_bits(&flat(&own.velocity), &flat(&velocity), "own velocity");
    // And the collection back, names with XML's special characters included.
    let mut pvd = PvdCollection::new();
    pvd.add(0.1, "vtk/a&b.vtp");
    pvd.add(1.0 / 3.0, "vtk/\"c\".vtp");
    let pvd_path = dir.join("frames.pvd");
    pvd.write(&pvd_path).unwrap();
    assert_eq!(read_pvd(&pvd_path).unwrap(), pvd);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn empty_particle_set_is_a_valid_vtp_with_no_points() {
    let dir = folder("empty");
    let path = dir.join("none.vtp");
    let frame = ParticleFrame {
        x: &[],
        y: &[],
        vx: &[],
        vy: &[],
        omega: &[],
        diameter: &[],
        id: &[],
    };
    write_particles_vtp(&path, &frame).unwrap();
    let read = read_one(&path);
    assert_eq!(read["number_of_points"], 0);
    assert_eq!(read["number_of_cells"], 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn particle_slices_of_different_lengths_are_refused_and_nothing_is_written() {
    let dir = folder("mismatch");
    let path = dir.join("bad.vtp");
    let frame = ParticleFrame {
        x: &[0.0, 1.0],
        y: &[0.0, 1.0],
        vx: &[0.0, 1.0],
        vy: &[0.0],
        omega: &[0.0, 1.0],
        diameter: &[1.0, 1.0],
        id: &[0, 1],
    };
    let error = write_particles_vtp(&path, &frame).unwrap_err();
    assert_eq!(error.kind(), std::io::ErrorKind::InvalidInput);
    assert_eq!(error.to_string(), "vy has 1 values, expected 2");
    assert!(!path.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Face values that are linear in the face index, so the cell-centre averages are known
/// by hand: u(i, j) on x-face i of row j, v(i, j) on y-face j of column i.
fn u_face(i: usize, j: usize) -> f64 {
    0.5 * i as f64 + 10.0 * j as f64
}
fn v_face(i: usize, j: usize) -> f64 {
    100.0 * i as f64 + 2.0 * j as f64 + 1.0
}

#[test]
fn gas_vtr_holds_cell_data_at_cell_centres_with_periodic_face_averages() {
    // 3 x 4 cells of 0.02 m x 0.225 m (a 0.06 m x 0.9 m pipe).
    let grid = Grid::new(3, 4, 0.06, 0.9, 0.003);
    let (nx, ny) = (3, 4);
    let voidage: Vec<f64> = (0..nx * ny).map(|k| 0.4 + 0.05 * k as f64).collect();
    let pressure: Vec<f64> = (0..nx * ny).map(|k| 101325.0 - 7.5 * k as f64).collect();
    let mut u = vec![f64::NAN; (nx + 1) * ny];
    let mut source_x = vec![f64::NAN; (nx + 1) * ny];
    for j in 0..ny {
        for i in 0..=nx {
            u[j * (nx + 1) + i] = u_face(i, j);
            source_x[j * (nx + 1) + i] = -3.0 * u_face(i, j);
        }
    }
    let mut v = vec![f64::NAN; nx * ny];
    let mut source_y = vec![f64::NAN; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            v[j * nx + i] = v_face(i, j);
            source_y[j * nx + i] = 0.25 * v_face(i, j);
        }
    }
    let dir = folder("gas");
    let path = dir.join("gas.vtr");
    let fields = GasFields {
        voidage: &voidage,
        u: &u,
        v: &v,
        pressure: &pressure,
        source_x: &source_x,
        source_y: &source_y,
    };
    write_gas_vtr(&path, &grid, &fields).unwrap();

    let read = read_one(&path);
    assert_eq!(read["dimensions"], serde_json::json!([4, 5, 1]));
    assert_eq!(read["number_of_points"], 20);
    assert_eq!(read["number_of_cells"], 12);
    assert_eq!(
        array_names(&read, "cell_data"),
        ["S_p", "eps", "gas_velocity", "pressure"]
    );
    assert_eq!(array_names(&read, "point_data"), Vec::<String>::new());
    assert_same_bits(&floats(&read["x"]), &[0.0, 0.02, 0.04, 0.06], "x nodes");
    for (k, &y) in floats(&read["y"]).iter().enumerate() {
        assert!((y - 0.225 * k as f64).abs() < 1e-15, "y node {k}: {y}");
    }
    assert_same_bits(&floats(&read["z"]), &[0.0], "z nodes");

    assert_same_bits(&array(&read, "cell_data", "eps", 1), &voidage, "eps");
    assert_same_bits(
        &array(&read, "cell_data", "pressure", 1),
        &pressure,
        "pressure",
    );
    let velocity = array(&read, "cell_data", "gas_velocity", 3);
    let source = array(&read, "cell_data", "S_p", 2);
    for j in 0..ny {
        for i in 0..nx {
            let cell = j * nx + i;
            // West/east average; south/north average, the top row's north face being
            // y-face 0 (periodic).
            let u_centre = 0.5 * i as f64 + 0.25 + 10.0 * j as f64;
            let north = if j + 1 == ny { 0 } else { j + 1 };
            let v_centre = 0.5 * (v_face(i, j) + v_face(i, north));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(
                close(velocity[3 * cell], u_centre),
                "u at cell ({i}, {j}): {}",
                velocity[3 * cell]
            );
            assert!(
                close(velocity[3 * cell + 1], v_centre),
                "v at cell ({i}, {j}): {}",
                velocity[3 * cell + 1]
            );
            assert_eq!(velocity[3 * cell + 2], 0.0);
            assert!(
                close(source[2 * cell], -3.0 * u_centre),
                "S_p,x at ({i}, {j})"
            );
            assert!(
                close(source[2 * cell + 1], 0.25 * v_centre),
                "S_p,y at ({i}, {j})"
            );
        }
    }
    // The top row really wraps: v there averages rows 3 and 0, not 3 and 4.
    assert_eq!(
        velocity[3 * (3 * nx) + 1],
        0.5 * (v_face(0, 3) + v_face(0, 0))
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gas_field_of_the_wrong_location_is_refused_with_its_name() {
    // u given at cell centres (nx * ny) instead of on the x-faces ((nx + 1) * ny).
    let grid = Grid::new(3, 4, 0.06, 0.9, 0.003);
    let cells = vec![0.0; 12];
    let dir = folder("wrong-location");
    let path = dir.join("gas.vtr");
    let fields = GasFields {
        voidage: &cells,
        u: &cells,
        v: &cells,
        pressure: &cells,
        source_x: &cells,
        source_y: &cells,
    };
    let error = write_gas_vtr(&path, &grid, &fields).unwrap_err();
    assert_eq!(error.kind(), std::io::ErrorKind::InvalidInput);
    assert_eq!(error.to_string(), "u has 12 values, expected 16");
    assert!(!path.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pvd_collection_lists_every_file_with_its_time_and_each_opens_in_vtk() {
    let dir = folder("pvd");
    let grid = Grid::new(2, 3, 0.06, 0.9, 0.003);
    let mut particles = PvdCollection::new();
    let mut gas = PvdCollection::new();
    let times = [0.0, 0.05, 1.0 / 3.0];
    let cells = vec![0.5; 6];
    let x_faces = vec![0.0; 9];
    for (k, &time) in times.iter().enumerate() {
        // k + 1 particles in the k-th file, so each entry is told apart by its size.
        let n = k + 1;
        let along: Vec<f64> = (0..n).map(|p| 0.1 * p as f64).collect();
        let name = format!("particles & {k:04}.vtp");
        let ids: Vec<u64> = (0..n as u64).collect();
        let (across, still, up, size) =
            (vec![0.03; n], vec![0.0; n], vec![time; n], vec![0.003; n]);
        let frame = ParticleFrame {
            x: &across,
            y: &along,
            vx: &still,
            vy: &up,
            omega: &still,
            diameter: &size,
            id: &ids,
        };
        write_particles_vtp(&dir.join(&name), &frame).unwrap();
        particles.add(time, name);
        particles.write(&dir.join("particles.pvd")).unwrap();
        let gas_name = format!("gas_{k:04}.vtr");
        let pressure = vec![time; 6];
        let fields = GasFields {
            voidage: &cells,
            u: &x_faces,
            v: &cells,
            pressure: &pressure,
            source_x: &x_faces,
            source_y: &cells,
        };
        write_gas_vtr(&dir.join(&gas_name), &grid, &fields).unwrap();
        gas.add(time, gas_name);
        gas.write(&dir.join("gas.pvd")).unwrap();
    }
    assert_eq!(particles.entries.len(), 3);

    let particles_pvd = dir.join("particles.pvd");
    let gas_pvd = dir.join("gas.pvd");
    let read = vtk_read(&[&particles_pvd, &gas_pvd]);
    let entries = read[particles_pvd.to_str().unwrap()]["entries"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(entries.len(), 3);
    for (k, entry) in entries.iter().enumerate() {
        assert_eq!(
            float(&entry["timestep"]).to_bits(),
            times[k].to_bits(),
            "entry {k} time"
        );
        assert_eq!(entry["file"], format!("particles & {k:04}.vtp"));
        assert_eq!(entry["data"]["number_of_points"], k as u64 + 1);
        assert_eq!(
            array(&entry["data"], "point_data", "velocity", 3)[1],
            times[k]
        );
    }
    let entries = read[gas_pvd.to_str().unwrap()]["entries"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(entries.len(), 3);
    for (k, entry) in entries.iter().enumerate() {
        assert_eq!(float(&entry["timestep"]), times[k]);
        assert_eq!(entry["data"]["number_of_cells"], 6);
        assert_eq!(
            array(&entry["data"], "cell_data", "pressure", 1),
            vec![times[k]; 6]
        );
    }
    // Only the finished files: no temporaries left from the atomic writes.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), 8, "{names:?}");
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn gas3_vtr_holds_the_3d_cells_in_vtk_order_with_the_round_walls_open_fraction() {
    use plugflow::grid3d::{Grid3, Shape};
    use plugflow::output::vtk::{write_gas3_vtr, GasFields3};
    // 4 x 3 cells across (x, z), 3 along the axis, the round pipe of 0.06 m.
    let grid = Grid3::new(4, 3, 3, 0.06, 0.9, Shape::Round).unwrap();
    let (nx, nz, ny) = (4, 3, 3);
    let mut voidage = vec![0.0; grid.cell_count()];
    let mut pressure = vec![0.0; grid.cell_count()];
    let mut u = vec![0.0; grid.x_face_count()];
    let mut w = vec![0.0; grid.z_face_count()];
    let mut v = vec![0.0; grid.y_face_count()];
    // Each value names its place: cells and y-faces 100 j + 10 k + i, x-faces and
    // z-faces the same with their own i or k.
    let tag = |i: usize, k: usize, j: usize| (100 * j + 10 * k + i) as f64;
    for j in 0..ny {
        for k in 0..nz {
            for i in 0..nx {
                voidage[grid.cell(i, k, j)] = 0.001 * tag(i, k, j);
                pressure[grid.cell(i, k, j)] = -tag(i, k, j);
                v[grid.y_face(i, k, j)] = tag(i, k, j);
            }
            for i in 0..=nx {
                u[grid.x_face(i, k, j)] = tag(i, k, j);
            }
        }
        for k in 0..=nz {
            for i in 0..nx {
                w[grid.z_face(i, k, j)] = tag(i, k, j);
            }
        }
    }
    let dir = folder("gas3");
    let path = dir.join("gas.vtr");
    let fields = GasFields3 {
        voidage: &voidage,
        u: &u,
        w: &w,
        v: &v,
        pressure: &pressure,
    };
    write_gas3_vtr(&path, &grid, &fields).unwrap();
    let read = read_one(&path);
    assert_eq!(read["dimensions"], serde_json::json!([5, 4, 4]));
    assert_eq!(read["number_of_cells"], 36);
    assert_eq!(
        array_names(&read, "cell_data"),
        ["eps", "gas_velocity", "open_fraction", "pressure"]
    );
    assert_eq!(floats(&read["z"]).len(), 4);
    let eps = array(&read, "cell_data", "eps", 1);
    let velocity = array(&read, "cell_data", "gas_velocity", 3);
    let open = array(&read, "cell_data", "open_fraction", 1);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                // VTK's order: x fastest, then y, then z.
                let c = i + nx * (j + ny * k);
                assert_eq!(eps[c], voidage[grid.cell(i, k, j)], "eps ({i}, {k}, {j})");
                let north = (j + 1) % ny;
                let expected = [
                    0.5 * (tag(i, k, j) + tag(i + 1, k, j)),
                    0.5 * (tag(i, k, j) + tag(i, k, north)),
                    0.5 * (tag(i, k, j) + tag(i, k + 1, j)),
                ];
                for (m, e) in expected.iter().enumerate() {
                    assert!((velocity[3 * c + m] - e).abs() < 1e-12, "({i}, {k}, {j})");
                }
                assert_eq!(open[c], grid.open_area_fraction(i, k));
            }
        }
    }
    // The round wall: the corner cells are cut, the centre ones whole.
    assert!(open[0] > 0.0 && open[0] < 1.0, "{}", open[0]);
    assert_eq!(open[1 + nx * ny], 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}
