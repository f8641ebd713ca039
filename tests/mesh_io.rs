//! Mesh readers and writers: Abaqus `.inp`, VTK `.vtu` / `.pvd` (checked
//! against Python's meshio as an independent reader), and the ArtiSynth
//! tongue.

mod common;

use glossa::mesh::vtu::{self, Field};
use glossa::mesh::{abaqus, artisynth, block, Mesh, MeshError, MuscleSet};
use glossa::muscle_names::MuscleName;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------
// Helpers.

fn assert_same_mesh(a: &Mesh, b: &Mesh) {
    assert_eq!(a.nodes, b.nodes, "nodes differ");
    assert_eq!(a.node_ids, b.node_ids, "node ids differ");
    assert_eq!(a.elements, b.elements, "elements differ");
    assert_eq!(a.element_ids, b.element_ids, "element ids differ");
    assert_eq!(a.node_sets, b.node_sets, "node sets differ");
    assert_eq!(a.muscles.len(), b.muscles.len(), "muscle counts differ");
    for (m, n) in a.muscles.iter().zip(&b.muscles) {
        assert_eq!(m.name, n.name);
        assert_eq!(m.elements, n.elements, "elements of {} differ", m.name);
        for (x, y) in m.fibres.iter().zip(&n.fibres) {
            for i in 0..3 {
                // validate() renormalises: at most a rounding of difference.
                assert!(
                    (x[i] - y[i]).abs() <= 1e-15,
                    "fibre of {}: {x:?} vs {y:?}",
                    m.name
                );
            }
        }
    }
}

/// A block with two muscles (one sided), fibres normalised by validate().
fn muscled_block() -> Mesh {
    let mut m = block([3, 2, 2], [0.03, 0.02, 0.02]);
    m.muscles.push(MuscleSet {
        name: MuscleName::parse("GGP").unwrap(),
        elements: vec![0, 2, 5, 11],
        fibres: vec![
            [0.0, 0.0, 1.0],
            [0.3, 0.4, 0.5],
            [1.0, 0.0, 0.0],
            [-0.2, 0.1, 0.7],
        ],
    });
    m.muscles.push(MuscleSet {
        name: MuscleName::parse("STY_L").unwrap(),
        elements: vec![1, 2],
        fibres: vec![[0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
    });
    m.validate().unwrap();
    m
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

// ---------------------------------------------------------------------------
// Abaqus.

fn good_inp() -> String {
    let m = block([2, 2, 2], [0.02, 0.02, 0.02]);
    let mut s = String::from("** a 2x2x2 block with two muscles\n*Heading\n glossa test block\n");
    s.push_str("*node, nset=all\n");
    for (i, p) in m.nodes.iter().enumerate() {
        writeln!(s, "{}, {:?}, {:?}, {:?}", i + 1, p[0], p[1], p[2]).unwrap();
    }
    let conn =
        |e: usize| -> Vec<String> { m.elements[e].iter().map(|&n| (n + 1).to_string()).collect() };
    s.push_str("*Element, type=C3D8, ELSET=ggp\n");
    for e in 0..4 {
        let c = conn(e);
        if e == 1 {
            // A record continued over two lines.
            writeln!(
                s,
                "{}, {},\n  {}",
                e + 1,
                c[..4].join(", "),
                c[4..].join(", ")
            )
            .unwrap();
        } else {
            writeln!(s, "{}, {}", e + 1, c.join(", ")).unwrap();
        }
    }
    s.push_str("** the upper layer\n*ELEMENT, TYPE=C3D8R\n");
    for e in 4..8 {
        writeln!(s, "{}, {}", e + 1, conn(e).join(", ")).unwrap();
    }
    s.push_str("*NSET, NSET=bottom\n1, 2, 3, 4, 5,\n6, 7, 8, 9\n");
    s.push_str("*Nset, nset=left, generate\n1, 25, 3\n");
    s.push_str("*ELSET, ELSET=GGP, GENERATE\n5, 6\n");
    s.push_str("*Elset, elset=sty_l\n7, 8\n");
    s.push_str("*DISTRIBUTION, NAME=GGP_FIBRE, LOCATION=ELEMENT\n, 1., 0., 0.\n");
    for e in 1..=6 {
        writeln!(s, "{e}, 0., 0., 2.").unwrap();
    }
    s.push_str("*Distribution, name=STY_L_Fibre, location=element\n7, 1, 1, 0\n8, 0, 1, 0\n");
    s.push_str("*STEP\n*STATIC\n0.1, 1.0\n*END STEP\n");
    s
}

/// `Mesh::quality` on blocks of known elements: the edge spread, the edge
/// ratio, the scaled Jacobian and the uniform share.
#[test]
fn element_quality_of_known_blocks() {
    // 4 x 2 x 1 elements of 2 x 3 x 4 mm: every element alike.
    let m = block([4, 2, 1], [0.008, 0.006, 0.004]);
    let q = m.quality();
    for v in [
        q.shortest_edge_m.min,
        q.shortest_edge_m.median,
        q.shortest_edge_m.max,
    ] {
        assert!((v - 0.002).abs() < 1e-15, "{v}");
    }
    assert!((q.edge_ratio.max - 2.0).abs() < 1e-12);
    assert!((q.scaled_jacobian.min - 1.0).abs() < 1e-12);
    assert_eq!(q.uniform_share, 1.0);
    assert_eq!(m.info().quality, q);
    // Elements four times as long as they are thick are not uniform.
    let flat = block([2, 2, 2], [0.008, 0.008, 0.002]);
    let q = flat.quality();
    assert!((q.edge_ratio.min - 4.0).abs() < 1e-12);
    assert_eq!(q.uniform_share, 0.0);
    // A mesh with one element in ten a tenth as thick: the thin ones fall
    // short of 0.6 of the median shortest edge.
    let mut layered = block([10, 1, 1], [0.01, 0.001, 0.001]);
    for p in &mut layered.nodes {
        // x nodes at 0, 0.1 mm, 1.1 mm, ...: the first element is thin.
        let i = (p[0] / 0.001).round();
        p[0] = if i == 0.0 {
            0.0
        } else {
            0.001 * (i - 1.0) + 0.0001
        };
    }
    let q = layered.quality();
    assert!((q.shortest_edge_m.min - 0.0001).abs() < 1e-15);
    assert!((q.uniform_share - 0.9).abs() < 1e-12, "{}", q.uniform_share);
    // Percentiles are the sorted values' entries at (n - 1) p.
    let values: Vec<f64> = (0..101).map(f64::from).collect();
    let s = glossa::mesh::Spread::of(&values);
    assert_eq!((s.min, s.p1, s.p5, s.median), (0.0, 1.0, 5.0, 50.0));
    assert_eq!((s.p95, s.p99, s.max), (95.0, 99.0, 100.0));
}

#[test]
fn abaqus_good_file_parses() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "block.inp", &good_inp());
    let m = abaqus::read_inp(&p).unwrap();
    assert_eq!(m.nodes.len(), 27);
    assert_eq!(m.elements.len(), 8);
    assert_eq!(m.node_ids, (1..=27).collect::<Vec<u64>>());
    assert_eq!(m.elements, block([2, 2, 2], [0.02; 3]).elements);
    assert_eq!(m.node_sets["all"].len(), 27);
    assert_eq!(m.node_sets["bottom"], (0..9).collect::<Vec<u32>>());
    assert_eq!(
        m.node_sets["left"],
        (0..27).step_by(3).collect::<Vec<u32>>()
    );
    let ggp = m.muscle("GGP").unwrap();
    assert_eq!(ggp.elements, vec![0, 1, 2, 3, 4, 5]);
    assert!(ggp.fibres.iter().all(|a| *a == [0.0, 0.0, 1.0]));
    let sty = m.muscle("STY_L").unwrap();
    assert_eq!(sty.elements, vec![6, 7]);
    let h = 0.5f64.sqrt();
    assert!((sty.fibres[0][0] - h).abs() < 1e-15 && (sty.fibres[0][1] - h).abs() < 1e-15);
    assert_eq!(m.source, p.display().to_string());
    assert!((m.volume() - 8e-6).abs() < 1e-18);
}

#[test]
fn abaqus_round_trip() {
    let m = muscled_block();
    let text = abaqus::write_inp(&m);
    let back = abaqus::parse_inp(&text, "roundtrip.inp").unwrap();
    assert_same_mesh(&m, &back);
    // Odd ids and coordinates survive too.
    let mut m2 = m.clone();
    m2.node_ids = m2.node_ids.iter().map(|i| i * 7 + 1000).collect();
    m2.element_ids = m2.element_ids.iter().map(|i| i * 3 + 5).collect();
    for p in &mut m2.nodes {
        p[0] += 1.0 / 3.0;
        p[2] = p[2] * 0.7 + 1e-9;
    }
    let back2 = abaqus::parse_inp(&abaqus::write_inp(&m2), "roundtrip2.inp").unwrap();
    assert_same_mesh(&m2, &back2);
}

const CUBE_NODES: &str = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n4, 0, 1, 0\n\
                          5, 0, 0, 1\n6, 1, 0, 1\n7, 1, 1, 1\n8, 0, 1, 1\n";
const CUBE_ELEMENT: &str = "*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8\n";

/// Writes a bad file and returns its error and message (with the path).
fn bad(name: &str, text: &str) -> (MeshError, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), name, text);
    let e = match abaqus::read_inp(&p) {
        Ok(_) => panic!("{name}: the bad file was accepted:\n{text}"),
        Err(e) => e,
    };
    let msg = e.to_string();
    let file = p.display().to_string();
    assert!(
        msg.contains(&file),
        "{name}: message does not name the file: {msg}"
    );
    println!("{name}: {msg}");
    (e, msg, file)
}

#[test]
fn abaqus_inverted_element() {
    let text = format!("{CUBE_NODES}*ELEMENT, TYPE=C3D8\n1, 5, 6, 7, 8, 1, 2, 3, 4\n");
    let (e, msg, _) = bad("inverted.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::BadJacobian {
                element: 1,
                kind: "inverted",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("element 1") && msg.contains("inverted"),
        "{msg}"
    );
}

#[test]
fn abaqus_degenerate_element() {
    // The top face collapsed onto the bottom (1 nm above it).
    let text = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 1, 1, 0\n4, 0, 1, 0\n\
                5, 0, 0, 1e-9\n6, 1, 0, 1e-9\n7, 1, 1, 1e-9\n8, 0, 1, 1e-9\n"
        .to_string()
        + CUBE_ELEMENT;
    let (e, msg, _) = bad("degenerate.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::BadJacobian {
                element: 1,
                kind: "degenerate",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains("element 1") && msg.contains("degenerate"),
        "{msg}"
    );
}

#[test]
fn abaqus_unreferenced_node() {
    let text = format!("{CUBE_NODES}9, 2, 2, 2\n{CUBE_ELEMENT}");
    let (e, msg, _) = bad("unreferenced.inp", &text);
    assert!(
        matches!(e, MeshError::UnreferencedNode { node: 9, .. }),
        "{e:?}"
    );
    assert!(msg.contains("node 9"), "{msg}");
}

#[test]
fn abaqus_duplicate_node_id() {
    let text = CUBE_NODES.replace("2, 1, 0, 0", "1, 1, 0, 0") + CUBE_ELEMENT;
    let (e, msg, file) = bad("dupnode.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::DuplicateNodeId {
                id: 1,
                line: 3,
                first_line: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains(&format!("{file}:3:")) && msg.contains("line 2"),
        "{msg}"
    );
}

#[test]
fn abaqus_duplicate_element_id() {
    let text = format!("{CUBE_NODES}{CUBE_ELEMENT}1, 1, 2, 3, 4, 5, 6, 7, 8\n");
    let (e, msg, file) = bad("dupelem.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::DuplicateElementId {
                id: 1,
                line: 12,
                first_line: 11,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains(&format!("{file}:12:")) && msg.contains("line 11"),
        "{msg}"
    );
}

#[test]
fn abaqus_missing_node() {
    let text = format!("{CUBE_NODES}*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 99\n");
    let (e, msg, file) = bad("missingnode.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::MissingNode {
                line: 11,
                element: 1,
                node: 99,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.contains(&format!("{file}:11:")) && msg.contains("node 99"),
        "{msg}"
    );
}

#[test]
fn abaqus_unknown_muscle_name() {
    let text = format!("{CUBE_NODES}{CUBE_ELEMENT}*ELSET, ELSET=TONGUE_BODY\n1\n");
    let (e, msg, file) = bad("unknownmuscle.inp", &text);
    assert!(
        matches!(&e, MeshError::UnknownMuscle { line: 12, name, .. } if name == "TONGUE_BODY"),
        "{e:?}"
    );
    assert!(
        msg.contains(&format!("{file}:12:")) && msg.contains("TONGUE_BODY"),
        "{msg}"
    );
    // The same on *ELEMENT, ELSET=.
    let text =
        format!("{CUBE_NODES}*ELEMENT, TYPE=C3D8, ELSET=Volume1\n1, 1, 2, 3, 4, 5, 6, 7, 8\n");
    let (e, msg, file) = bad("unknownmuscle2.inp", &text);
    assert!(
        matches!(e, MeshError::UnknownMuscle { line: 10, .. }),
        "{e:?}"
    );
    assert!(msg.contains(&format!("{file}:10:")), "{msg}");
}

#[test]
fn abaqus_zero_length_fibre() {
    let text = format!(
        "{CUBE_NODES}{CUBE_ELEMENT}*ELSET, ELSET=GGP\n1\n\
         *DISTRIBUTION, NAME=GGP_FIBRE, LOCATION=ELEMENT\n1, 0, 0, 0\n"
    );
    let (e, msg, _) = bad("zerofibre.inp", &text);
    assert!(
        matches!(&e, MeshError::ZeroFibre { element: 1, muscle, .. } if muscle == "GGP"),
        "{e:?}"
    );
    assert!(msg.contains("GGP") && msg.contains("element 1"), "{msg}");
}

#[test]
fn abaqus_non_hexahedral_element_type() {
    let text = format!("{CUBE_NODES}*ELEMENT, TYPE=C3D4\n1, 1, 2, 3, 5\n");
    let (e, msg, file) = bad("tet.inp", &text);
    assert!(matches!(e, MeshError::Parse { line: 10, .. }), "{e:?}");
    assert!(
        msg.contains(&format!("{file}:10:")) && msg.contains("C3D4"),
        "{msg}"
    );
}

#[test]
fn abaqus_garbage_numbers() {
    let text = CUBE_NODES.replace("3, 1, 1, 0", "3, 1, abc, 0") + CUBE_ELEMENT;
    let (e, msg, file) = bad("garbage.inp", &text);
    assert!(matches!(e, MeshError::Parse { line: 4, .. }), "{e:?}");
    assert!(
        msg.contains(&format!("{file}:4:")) && msg.contains("abc"),
        "{msg}"
    );
    let text = format!("{CUBE_NODES}*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8.5\n");
    let (e, msg, file) = bad("garbage2.inp", &text);
    assert!(matches!(e, MeshError::Parse { line: 11, .. }), "{e:?}");
    assert!(msg.contains(&format!("{file}:11:")), "{msg}");
}

#[test]
fn abaqus_muscle_and_set_errors() {
    // A muscle element without a fibre.
    let text = format!("{CUBE_NODES}{CUBE_ELEMENT}*ELSET, ELSET=GGP\n1\n");
    let (e, msg, _) = bad("nofibre.inp", &text);
    assert!(
        matches!(&e, MeshError::BadMuscleSet { muscle, .. } if muscle == "GGP"),
        "{e:?}"
    );
    assert!(msg.contains("element 1"), "{msg}");
    // Fibres for a muscle without a set.
    let text = format!(
        "{CUBE_NODES}{CUBE_ELEMENT}*ELSET, ELSET=GGP\n1\n\
         *DISTRIBUTION, NAME=GGP_FIBRE, LOCATION=ELEMENT\n1, 0, 0, 1\n\
         *DISTRIBUTION, NAME=HG_FIBRE, LOCATION=ELEMENT\n1, 0, 0, 1\n"
    );
    let (e, msg, file) = bad("strayfibre.inp", &text);
    assert!(matches!(e, MeshError::Parse { line: 17, .. }), "{e:?}");
    assert!(
        msg.contains(&format!("{file}:17:")) && msg.contains("HG"),
        "{msg}"
    );
    // A fibre for an element outside the set, and for an undefined element.
    let two = format!(
        "{CUBE_NODES}9, 2, 0, 0\n10, 2, 1, 0\n11, 2, 0, 1\n12, 2, 1, 1\n\
         *ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 4, 5, 6, 7, 8\n2, 2, 9, 10, 3, 6, 11, 12, 7\n\
         *ELSET, ELSET=GGP\n1\n*DISTRIBUTION, NAME=GGP_FIBRE, LOCATION=ELEMENT\n1, 0, 0, 1\n"
    );
    assert!(abaqus::parse_inp(&two, "two.inp").is_ok());
    let (e, msg, file) = bad("strayfibre2.inp", &format!("{two}2, 0, 0, 1\n"));
    assert!(matches!(e, MeshError::Parse { line: 21, .. }), "{e:?}");
    assert!(
        msg.contains(&format!("{file}:21:")) && msg.contains("not in the set"),
        "{msg}"
    );
    let (e, msg, file) = bad("strayfibre3.inp", &format!("{two}3, 0, 0, 1\n"));
    assert!(
        matches!(
            e,
            MeshError::MissingElement {
                line: 21,
                element: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains(&format!("{file}:21:")), "{msg}");
    // A set that names an undefined element or node.
    let text = format!("{CUBE_NODES}{CUBE_ELEMENT}*ELSET, ELSET=GGP\n1, 2\n");
    let (e, msg, file) = bad("missingelem.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::MissingElement {
                line: 13,
                element: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(msg.contains(&format!("{file}:13:")), "{msg}");
    let text = format!("{CUBE_NODES}{CUBE_ELEMENT}*NSET, NSET=fixed\n1, 42\n");
    let (e, msg, file) = bad("missingsetnode.inp", &text);
    assert!(matches!(e, MeshError::Parse { line: 13, .. }), "{e:?}");
    assert!(
        msg.contains(&format!("{file}:13:")) && msg.contains("42"),
        "{msg}"
    );
}

#[test]
fn read_mesh_dispatches_on_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let inp = write(dir.path(), "m.INP", &abaqus::write_inp(&m));
    assert_same_mesh(&m, &glossa::mesh::read_mesh(&inp).unwrap());
    let v = dir.path().join("m.vtu");
    vtu::write_mesh(&m, &v).unwrap();
    assert_same_mesh(&m, &glossa::mesh::read_mesh(&v).unwrap());
    let other = write(dir.path(), "m.stl", "solid");
    assert!(matches!(
        glossa::mesh::read_mesh(&other),
        Err(MeshError::Invalid { .. })
    ));
}

// ---------------------------------------------------------------------------
// VTU.

fn frame_fields(m: &Mesh) -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let pos: Vec<[f64; 3]> = m
        .nodes
        .iter()
        .map(|p| [p[0] + 0.1 * p[2], p[1], p[2] * 0.9])
        .collect();
    let disp: Vec<f64> = pos
        .iter()
        .zip(&m.nodes)
        .flat_map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
        .collect();
    let stress: Vec<f64> = (0..m.elements.len())
        .map(|e| 1000.0 + 12.5 * e as f64)
        .collect();
    (pos, disp, stress)
}

#[test]
fn vtu_mesh_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let p = dir.path().join("block.vtu");
    vtu::write_mesh(&m, &p).unwrap();
    let back = vtu::read_mesh(&p).unwrap();
    assert_same_mesh(&m, &back);
    assert_eq!(back.source, p.display().to_string());
    // No temporary file is left beside it.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    // The file holds the schema's arrays.
    let text = std::fs::read_to_string(&p).unwrap();
    for name in [
        "node_id",
        "set_x0",
        "element_id",
        "muscle_GGP",
        "fibre_GGP",
        "muscle_STY_L",
        "fibre_STY_L",
    ] {
        assert!(
            text.contains(&format!("Name=\"{name}\"")),
            "no {name} array"
        );
    }
}

/// Writes `m`'s frame of [`frame_fields`] (displacement and stress) to `p`.
fn write_block_frame(p: &Path, m: &Mesh) {
    let (pos, disp, stress) = frame_fields(m);
    vtu::write_frame(
        p,
        m,
        &pos,
        &[Field {
            name: "displacement",
            components: 3,
            values: &disp,
        }],
        &[Field {
            name: "stress",
            components: 1,
            values: &stress,
        }],
    )
    .unwrap();
}

#[test]
fn vtu_frame_round_trip_and_pvd() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let (pos, disp, stress) = frame_fields(&m);
    let p = dir.path().join("frame_0001.vtu");
    write_block_frame(&p, &m);
    let f = vtu::read_frame(&p).unwrap();
    assert_eq!(f.points, pos);
    assert_eq!(f.cells, m.elements);
    let (c, d) = &f.point_data["displacement"];
    assert_eq!(*c, 3);
    assert_eq!(d.len(), disp.len());
    for (a, b) in d.iter().zip(&disp) {
        assert!((a - b).abs() <= 1e-7 * b.abs().max(1e-3), "{a} vs {b}");
    }
    let (c, s) = &f.cell_data["stress"];
    assert_eq!(*c, 1);
    assert_eq!(s, &stress); // exactly representable in f32
    let ids: Vec<f64> = m.node_ids.iter().map(|&i| i as f64).collect();
    assert_eq!(f.point_data["node_id"], (1, ids));
    let mut ggp = vec![0.0; m.elements.len()];
    for &e in &m.muscle("GGP").unwrap().elements {
        ggp[e as usize] = 1.0;
    }
    assert_eq!(f.cell_data["muscle_GGP"], (1, ggp));
    assert!(f.cell_data.contains_key("muscle_STY_L"));
    assert!(f.point_data.contains_key("set_z0"));

    // A wrong field length is refused, and nothing is written.
    let bad = dir.path().join("bad.vtu");
    let err = vtu::write_frame(
        &bad,
        &m,
        &pos,
        &[Field {
            name: "u",
            components: 3,
            values: &stress,
        }],
        &[],
    );
    assert!(err.is_err());
    assert!(!bad.exists());

    // The collection.
    let pvd = dir.path().join("run.pvd");
    vtu::write_pvd(
        &pvd,
        &[
            (0.0, "frame_0000.vtu".into()),
            (0.0125, "frame_0001.vtu".into()),
        ],
    )
    .unwrap();
    let entries = vtu::read_pvd(&pvd).unwrap();
    assert_eq!(
        entries,
        vec![
            (0.0, dir.path().join("frame_0000.vtu")),
            (0.0125, dir.path().join("frame_0001.vtu"))
        ]
    );
    assert_eq!(vtu::read_frame(&entries[1].1).unwrap(), f);
}

#[test]
fn vtu_refuses_other_cells_and_broken_files() {
    let dir = tempfile::tempdir().unwrap();
    let tet = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="4" NumberOfCells="1">
      <Points>
        <DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1</DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">10</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;
    let p = write(dir.path(), "tet.vtu", tet);
    let e = vtu::read_frame(&p).unwrap_err();
    let msg = e.to_string();
    println!("{msg}");
    assert!(
        msg.contains(&p.display().to_string()) && msg.contains("cell 0") && msg.contains(":11:"),
        "{msg}"
    );
    assert!(vtu::read_mesh(&p).is_err());

    let m = muscled_block();
    let good = dir.path().join("good.vtu");
    vtu::write_mesh(&m, &good).unwrap();
    let text = std::fs::read_to_string(&good).unwrap();
    let broken = write(
        dir.path(),
        "broken.vtu",
        &text.replacen("0.01 ", "0.01x ", 1),
    );
    let msg = vtu::read_mesh(&broken).unwrap_err().to_string();
    println!("{msg}");
    assert!(
        msg.contains("broken.vtu:") && msg.contains("0.01x"),
        "{msg}"
    );
    let truncated = write(dir.path(), "truncated.vtu", &text[..text.len() / 2]);
    assert!(vtu::read_mesh(&truncated).is_err());
    let renamed = write(
        dir.path(),
        "renamed.vtu",
        &text.replace("muscle_GGP", "muscle_FOO"),
    );
    assert!(matches!(
        vtu::read_mesh(&renamed),
        Err(MeshError::UnknownMuscle { .. })
    ));
}

// ---------------------------------------------------------------------------
// An independent reader: Python's meshio.

fn meshio(script: &str, file: &Path) -> serde_json::Value {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(file)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run python3 ({e}): install Python 3 and then `pip install meshio`")
        });
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        if stderr.contains("No module named") {
            panic!("Python's meshio is missing: `pip install meshio` (CI installs it)\n{stderr}");
        }
        panic!("meshio failed to read {}:\n{stderr}", file.display());
    }
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "bad output from the meshio script ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

const MESHIO_SCRIPT: &str = r#"
import sys, json
import meshio
m = meshio.read(sys.argv[1])
def flat(a):
    return [float(x) for x in a.reshape(-1)]
print(json.dumps({
    "points": int(len(m.points)),
    "points_flat": flat(m.points),
    "cells": [[c.type, int(len(c.data))] for c in m.cells],
    "connectivity": [int(x) for x in m.cells[0].data.reshape(-1)],
    "point_data": {k: flat(v) for k, v in m.point_data.items()},
    "cell_data": {k: flat(v[0]) for k, v in m.cell_data.items()},
}))
"#;

#[test]
fn meshio_reads_meshes_and_frames() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let p = dir.path().join("mesh.vtu");
    vtu::write_mesh(&m, &p).unwrap();
    let j = meshio(MESHIO_SCRIPT, &p);
    assert_eq!(j["points"], m.nodes.len());
    assert_eq!(
        j["cells"],
        serde_json::json!([["hexahedron", m.elements.len()]])
    );
    let conn: Vec<u64> = m.elements.iter().flatten().map(|&n| u64::from(n)).collect();
    assert_eq!(j["connectivity"], serde_json::json!(conn));
    let pts: Vec<f64> = m.nodes.iter().flatten().copied().collect();
    assert_eq!(j["points_flat"], serde_json::json!(pts));
    let ggp = m.muscle("GGP").unwrap();
    let mut fib = vec![0.0; 3 * m.elements.len()];
    let mut member = vec![0.0; m.elements.len()];
    for (k, &e) in ggp.elements.iter().enumerate() {
        fib[3 * e as usize..3 * e as usize + 3].copy_from_slice(&ggp.fibres[k]);
        member[e as usize] = 1.0;
    }
    assert_eq!(j["cell_data"]["fibre_GGP"], serde_json::json!(fib));
    assert_eq!(j["cell_data"]["muscle_GGP"], serde_json::json!(member));
    let ids: Vec<f64> = m.node_ids.iter().map(|&i| i as f64).collect();
    assert_eq!(j["point_data"]["node_id"], serde_json::json!(ids));

    // A binary frame.
    let (pos, disp, stress) = frame_fields(&m);
    let f = dir.path().join("frame.vtu");
    vtu::write_frame(
        &f,
        &m,
        &pos,
        &[Field {
            name: "displacement",
            components: 3,
            values: &disp,
        }],
        &[Field {
            name: "stress",
            components: 1,
            values: &stress,
        }],
    )
    .unwrap();
    let j = meshio(MESHIO_SCRIPT, &f);
    assert_eq!(j["points"], m.nodes.len());
    assert_eq!(
        j["cells"],
        serde_json::json!([["hexahedron", m.elements.len()]])
    );
    let pts: Vec<f64> = pos.iter().flatten().copied().collect();
    assert_eq!(j["points_flat"], serde_json::json!(pts));
    assert_eq!(j["cell_data"]["stress"], serde_json::json!(stress));
    let d: Vec<f64> = serde_json::from_value(j["point_data"]["displacement"].clone()).unwrap();
    assert_eq!(d.len(), disp.len());
    for (a, b) in d.iter().zip(&disp) {
        assert!((a - b).abs() <= 1e-7 * b.abs().max(1e-3), "{a} vs {b}");
    }
    assert_eq!(j["cell_data"]["muscle_GGP"], serde_json::json!(member));

    // And what meshio writes (binary, UInt64 header) glossa reads back.
    let w = dir.path().join("by_meshio.vtu");
    let script = r#"
import sys, meshio
m = meshio.read(sys.argv[1])
meshio.write(sys.argv[1].replace("frame.vtu", "by_meshio.vtu"), m, binary=True, compression=None)
print("{}")
"#;
    meshio(script, &f);
    let back = vtu::read_frame(&w).unwrap();
    assert_eq!(back.points, pos);
    assert_eq!(back.cells, m.elements);
    assert_eq!(back.cell_data["stress"].1, stress);
}

// ---------------------------------------------------------------------------
// The ArtiSynth tongue.

#[test]
fn artisynth_tongue_imports() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/artisynth-tongue");
    if !dir.join("tongue.node").exists() {
        common::skip_without_data("artisynth_tongue_imports", &dir);
        return;
    }
    let m = artisynth::read_artisynth(&dir).unwrap();
    assert_eq!(m.elements.len(), 740);
    assert_eq!(m.nodes.len(), 946);
    let names: Vec<String> = m.muscles.iter().map(|s| s.name.to_string()).collect();
    let mut expected = Vec::new();
    for b in [
        "GGP", "GGM", "GGA", "STY", "GH", "MH", "HG", "VERT", "TRANS", "IL",
    ] {
        expected.push(format!("{b}_L"));
        expected.push(format!("{b}_R"));
    }
    expected.push("SL".into());
    assert_eq!(names, expected);
    assert_eq!(m.node_sets["mandible"].len(), 59);
    assert_eq!(m.node_sets["hyoid"].len(), 56);

    let mut counts = String::new();
    for s in &m.muscles {
        assert!(!s.elements.is_empty(), "{} is empty", s.name);
        let side = s.name.to_string();
        for (k, &e) in s.elements.iter().enumerate() {
            let c = m.element_centroid(e as usize);
            if side.ends_with("_L") {
                assert!(
                    c[1] > 0.0,
                    "{side}: element {} at y = {}",
                    m.element_ids[e as usize],
                    c[1]
                );
            } else if side.ends_with("_R") {
                assert!(
                    c[1] < 0.0,
                    "{side}: element {} at y = {}",
                    m.element_ids[e as usize],
                    c[1]
                );
            }
            let a = s.fibres[k];
            let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-12, "{side}: fibre {a:?}");
        }
        write!(counts, " {}:{}", s.name, s.elements.len()).unwrap();
    }
    // Left and right are mirror images: same counts.
    for pair in m.muscles[..20].chunks(2) {
        assert_eq!(pair[0].elements.len(), pair[1].elements.len());
    }

    // Head frame: the mandible insertions are in front of (larger x than)
    // the hyoid insertions; the mid-sagittal plane is y = 0.
    let mean_x = |set: &str| {
        let s = &m.node_sets[set];
        s.iter().map(|&n| m.nodes[n as usize][0]).sum::<f64>() / s.len() as f64
    };
    assert!(mean_x("mandible") > mean_x("hyoid"));
    let (lo, hi) = m.bounding_box();
    assert!(
        (lo[1] + hi[1]).abs() < 1e-6,
        "not symmetric about y = 0: {lo:?} {hi:?}"
    );

    // Styloglossus fibres run back (-x) and up toward the styloid process.
    let sty = m.muscle("STY_L").unwrap();
    let mean: Vec<f64> = (0..3)
        .map(|i| sty.fibres.iter().map(|a| a[i]).sum::<f64>() / sty.fibres.len() as f64)
        .collect();
    println!("STY_L mean fibre direction {mean:?}");

    let v = m.volume();
    let info = m.info();
    println!(
        "ArtiSynth tongue: {} nodes, {} elements, volume {:.2} cm^3, bbox {:?} .. {:?} m, \
         worst scaled Jacobian {:.3} (element {})\n muscles:{counts}",
        m.nodes.len(),
        m.elements.len(),
        v * 1e6,
        lo,
        hi,
        info.worst_quality,
        info.worst_element
    );
    assert!(v > 50e-6 && v < 200e-6, "volume {v} m^3 is not tongue-like");
}

// ---------------------------------------------------------------------------
// Collapsed elements and absurd coordinates, in every reader.

/// A wedge written as a hexahedron: corners 3 and 4 (and 7 and 8) are one
/// node. Its Jacobian is positive at the eight quadrature points, so only
/// the repeated node tells that it is degenerate.
const WEDGE_NODES: &str = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 0.5, 1, 0\n\
                           5, 0, 0, 1\n6, 1, 0, 1\n7, 0.5, 1, 1\n";

#[test]
fn abaqus_element_listing_a_node_twice_is_refused_with_its_line() {
    let text = format!("{WEDGE_NODES}*ELEMENT, TYPE=C3D8\n1, 1, 2, 3, 3, 5, 6, 7, 7\n");
    let (e, msg, file) = bad("wedge.inp", &text);
    assert!(
        matches!(
            e,
            MeshError::RepeatedNode {
                element: 1,
                node: 3,
                first: 2,
                second: 3,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        msg.starts_with(&format!("{file}:9: element 1 lists node 3 twice")),
        "{msg}"
    );
}

#[test]
fn abaqus_absurd_coordinate_is_refused_naming_node_and_line() {
    let text = CUBE_NODES.replace("5, 0, 0, 1", "5, 0, 0, 1e30") + CUBE_ELEMENT;
    let (e, msg, file) = bad("far.inp", &text);
    assert!(
        matches!(e, MeshError::AbsurdCoordinate { node: 5, .. }),
        "{e:?}"
    );
    assert!(
        msg.starts_with(&format!("{file}:6: node 5 has coordinate 1e30 m")),
        "{msg}"
    );
}

#[test]
fn vtu_cell_listing_a_point_twice_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let wedge = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="6" NumberOfCells="1">
      <Points>
        <DataArray type="Float64" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0.5 1 0 0 0 1 1 0 1 0.5 1 1</DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">0 1 2 2 3 4 5 5</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">8</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">12</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;
    let p = write(dir.path(), "wedge.vtu", wedge);
    let msg = vtu::read_mesh(&p).unwrap_err().to_string();
    println!("{msg}");
    assert!(
        msg.starts_with(&format!("{}:9:", p.display()))
            && msg.contains("cell 0 lists point 2 twice (corners 2 and 3)"),
        "{msg}"
    );
}

#[test]
fn a_mesh_built_in_code_with_a_repeated_node_is_refused_by_validate() {
    let mut m = block([1, 1, 1], [0.01; 3]);
    m.elements[0][7] = m.elements[0][6];
    let e = m.validate().unwrap_err();
    assert!(
        matches!(
            e,
            MeshError::RepeatedNode {
                element: 1,
                first: 6,
                second: 7,
                ..
            }
        ),
        "{e:?}"
    );
}

/// The ArtiSynth tongue with its first element's second corner made its
/// first: refused naming tongue.elem, its line, the element and the node.
#[test]
fn artisynth_element_listing_a_node_twice_is_refused_with_its_line() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/artisynth-tongue");
    if !data.join("tongue.node").exists() {
        common::skip_without_data(
            "artisynth_element_listing_a_node_twice_is_refused_with_its_line",
            &data,
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(&data).unwrap() {
        let p = entry.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
        }
    }
    let elem = dir.path().join("tongue.elem");
    let text = std::fs::read_to_string(&elem).unwrap();
    let (k, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| !l.trim().is_empty())
        .unwrap();
    let toks: Vec<&str> = line.split_whitespace().collect();
    let mut edited: Vec<&str> = toks.clone();
    edited[1] = toks[0];
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[k] = edited.join(" ");
    std::fs::write(&elem, lines.join("\n") + "\n").unwrap();
    let msg = artisynth::read_artisynth(dir.path())
        .unwrap_err()
        .to_string();
    println!("{msg}");
    assert!(
        msg.starts_with(&format!(
            "{}:{}: element {} lists node {} twice (corners 0 and 1)",
            elem.display(),
            k + 1,
            toks[13],
            toks[0]
        )),
        "{msg}"
    );
}

/// Truncated XML is refused by name: a .vtu cut in half or without its
/// closing tags, and a result.pvd cut after its first data set (it read as
/// a complete collection of one frame).
#[test]
fn truncated_vtu_and_pvd_files_are_refused_as_truncated() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let good = dir.path().join("good.vtu");
    vtu::write_mesh(&m, &good).unwrap();
    let text = std::fs::read_to_string(&good).unwrap();
    let half = write(dir.path(), "half.vtu", &text[..text.len() / 2]);
    let msg = vtu::read_mesh(&half).unwrap_err().to_string();
    assert!(
        msg.contains("half.vtu:") && msg.contains("truncated") && !msg.contains("Points"),
        "{msg}"
    );
    let end = text.find("</Piece>").expect("a closing Piece tag");
    let unclosed = write(dir.path(), "unclosed.vtu", &text[..end]);
    let msg = vtu::read_mesh(&unclosed).unwrap_err().to_string();
    assert!(
        msg.contains("unclosed.vtu:") && msg.contains("truncated") && msg.contains("<Piece>"),
        "{msg}"
    );
    assert!(vtu::read_frame(&unclosed).is_err());

    let pvd = dir.path().join("result.pvd");
    vtu::write_pvd(
        &pvd,
        &[
            (0.0, "frame_0000.vtu".into()),
            (0.01, "frame_0001.vtu".into()),
            (0.02, "frame_0002.vtu".into()),
        ],
    )
    .unwrap();
    let text = std::fs::read_to_string(&pvd).unwrap();
    assert_eq!(vtu::read_pvd(&pvd).unwrap().len(), 3);
    let first = text.find("frame_0000.vtu").unwrap();
    let cut = first + text[first..].find('\n').unwrap() + 1;
    let cut_pvd = write(dir.path(), "cut.pvd", &text[..cut]);
    let msg = vtu::read_pvd(&cut_pvd).unwrap_err().to_string();
    assert!(
        msg.contains("cut.pvd:") && msg.contains("truncated"),
        "{msg}"
    );
}

/// A frame with NaN or infinite values names each such field, how many,
/// and the first point or cell (the renderer warns with it).
#[test]
fn a_frame_with_non_finite_values_names_them() {
    let dir = tempfile::tempdir().unwrap();
    let m = muscled_block();
    let p = dir.path().join("frame.vtu");
    write_block_frame(&p, &m);
    let mut f = vtu::read_frame(&p).unwrap();
    assert!(f.non_finite_fields().is_empty());
    let d = &mut f.point_data.get_mut("displacement").unwrap().1;
    d[3 * 5 + 1] = f64::NAN;
    d[3 * 7] = f64::INFINITY;
    let found = f.non_finite_fields();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(
        found[0].contains("displacement")
            && found[0].contains("2 non-finite")
            && found[0].contains("point 5"),
        "{found:?}"
    );
}
