//! The default tongue of `glossa::mesh::tongue`: counts, size, symmetry,
//! muscles and fibres, node sets, obstacles, determinism, landmarks, and the
//! shipped files in `meshes/`.

use glossa::mesh::tongue::{self, Resolution, TongueModel, OBSTACLE_NAMES};
use glossa::mesh::Mesh;
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::OnceLock;

fn model(res: Resolution) -> &'static TongueModel {
    static COARSE: OnceLock<TongueModel> = OnceLock::new();
    static FULL: OnceLock<TongueModel> = OnceLock::new();
    match res {
        Resolution::Coarse => COARSE.get_or_init(|| tongue::generate(Resolution::Coarse)),
        Resolution::Full => FULL.get_or_init(|| tongue::generate(Resolution::Full)),
    }
}

fn element_volumes(mesh: &Mesh) -> Vec<f64> {
    (0..mesh.elements.len())
        .map(|e| glossa::element::hex8::volume(&mesh.element_nodes(e)))
        .collect()
}

#[test]
fn summary_and_counts() {
    for res in Resolution::ALL {
        let m = model(res);
        let info = m.mesh.info();
        println!(
            "{res}: {} nodes, {} hexahedra, volume {:.2} cm^3, box {:?} .. {:?} cm, worst scaled Jacobian {:.3} (element {})",
            info.nodes,
            info.elements,
            info.volume_m3 * 1e6,
            info.bbox_min_m.map(|v| (v * 1e4).round() / 100.0),
            info.bbox_max_m.map(|v| (v * 1e4).round() / 100.0),
            info.worst_quality,
            info.worst_element
        );
        let vol = element_volumes(&m.mesh);
        let total: f64 = vol.iter().sum();
        for ms in &m.mesh.muscles {
            let v: f64 = ms.elements.iter().map(|&e| vol[e as usize]).sum();
            println!(
                "  {:6} {:5} elements {:5.1} % of the volume",
                ms.name.to_string(),
                ms.elements.len(),
                100.0 * v / total
            );
        }
        let l = tongue::landmarks(&m.mesh);
        println!(
            "  landmarks (cm): {:?}",
            [l.tip, l.blade, l.dorsum, l.root, l.left_side, l.right_side]
                .map(|i| m.mesh.nodes[i].map(|v| (v * 1e4).round() / 100.0))
        );
        for (k, v) in &m.mesh.node_sets {
            println!("  node set {k}: {} nodes", v.len());
        }
        for o in &m.obstacles {
            let gap = m
                .mesh
                .nodes
                .iter()
                .map(|p| o.signed_distance(*p).0)
                .fold(f64::INFINITY, f64::min);
            println!(
                "  obstacle {}: {} triangles, smallest gap {:.2} mm",
                o.name,
                o.triangles.len(),
                gap * 1e3
            );
        }
        assert!(
            info.worst_quality > 0.2,
            "{res}: worst scaled Jacobian {}",
            info.worst_quality
        );
        match res {
            Resolution::Full => {
                assert!((6000..=7000).contains(&info.elements), "{}", info.elements);
                assert!((8000..=9000).contains(&info.nodes), "{}", info.nodes);
            }
            Resolution::Coarse => {
                assert!(
                    info.elements <= 1000 && info.elements >= 500,
                    "{}",
                    info.elements
                );
            }
        }
    }
}

#[test]
fn size_matches_the_chapter() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let v = mesh.volume() * 1e6;
        assert!((60.0..=80.0).contains(&v), "{res}: volume {v} cm^3");
        let (lo, hi) = mesh.bounding_box();
        let length = (hi[0] - lo[0]) * 100.0;
        let width = (hi[1] - lo[1]) * 100.0;
        let height = (hi[2] - lo[2]) * 100.0;
        assert!((9.0..=11.0).contains(&length), "{res}: length {length} cm");
        assert!((4.5..=5.5).contains(&width), "{res}: width {width} cm");
        assert!((2.5..=5.0).contains(&height), "{res}: height {height} cm");
    }
    // Both resolutions are the same shape.
    let a = model(Resolution::Coarse).mesh.volume();
    let b = model(Resolution::Full).mesh.volume();
    assert!((a - b).abs() < 0.03 * b, "{a} vs {b}");
}

#[test]
fn exactly_mirror_symmetric() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let key = |p: [f64; 3]| (p[0].to_bits(), p[1].to_bits(), p[2].to_bits());
        let set: HashSet<_> = mesh.nodes.iter().map(|&p| key(p)).collect();
        for p in &mesh.nodes {
            let q = [p[0], if p[1] == 0.0 { 0.0 } else { -p[1] }, p[2]];
            assert!(set.contains(&key(q)), "{res}: no mirror image of {p:?}");
        }
        // Each muscle has as many elements on the left as on the right.
        for m in &mesh.muscles {
            let (mut l, mut r) = (0, 0);
            for &e in &m.elements {
                let c = mesh.element_centroid(e as usize);
                if c[1] > 0.0 {
                    l += 1;
                } else if c[1] < 0.0 {
                    r += 1;
                }
            }
            assert_eq!(
                l, r,
                "{res}: {} has {l} left and {r} right elements",
                m.name
            );
        }
    }
}

#[test]
fn generated_meshes_validate_and_are_deterministic() {
    for res in Resolution::ALL {
        let m = model(res);
        let mut again = m.mesh.clone();
        again.validate().unwrap();
        // Validation renormalises fibres, which may move their last bit.
        assert_eq!(again.nodes, m.mesh.nodes);
        assert_eq!(again.elements, m.mesh.elements);
        for (a, b) in again.muscles.iter().zip(&m.mesh.muscles) {
            assert_eq!(a.elements, b.elements);
            for (p, q) in a.fibres.iter().zip(&b.fibres) {
                assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-15));
            }
        }
        let second = tongue::try_generate(res).unwrap();
        assert_eq!(&second, m, "{res}: two runs differ");
        assert!(m.mesh.element_ids.iter().zip(1..).all(|(&id, k)| id == k));
    }
}

/// Volume-weighted mean of |a . axis| over a muscle's elements.
fn mean_alignment(mesh: &Mesh, vol: &[f64], name: &str, axis: [f64; 3]) -> f64 {
    let m = mesh.muscle(name).unwrap();
    let (mut s, mut w) = (0.0, 0.0);
    for (k, &e) in m.elements.iter().enumerate() {
        let a = m.fibres[k];
        s += vol[e as usize] * (a[0] * axis[0] + a[1] * axis[1] + a[2] * axis[2]).abs();
        w += vol[e as usize];
    }
    s / w
}

#[test]
fn eleven_muscles_with_fibres_in_the_expected_sense() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let vol = element_volumes(mesh);
        let total: f64 = vol.iter().sum();
        let names = [
            "GGA", "GGM", "GGP", "STY", "HG", "VERT", "TRANS", "SL", "IL", "GH", "MH",
        ];
        assert_eq!(mesh.muscles.len(), 11);
        for name in names {
            let m = mesh
                .muscle(name)
                .unwrap_or_else(|| panic!("{res}: no {name}"));
            assert!(m.name.side.is_none(), "{name} is one set with both sides");
            assert!(!m.elements.is_empty(), "{res}: {name} is empty");
            for a in &m.fibres {
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                assert!((n - 1.0).abs() < 1e-12, "{res}: {name} fibre {a:?}");
            }
            let frac = m.elements.iter().map(|&e| vol[e as usize]).sum::<f64>() / total;
            assert!(
                frac > 0.02 && frac < 0.45,
                "{res}: {name} is {frac} of the volume"
            );
        }
        let gg: f64 = ["GGA", "GGM", "GGP"]
            .iter()
            .flat_map(|n| mesh.muscle(n).unwrap().elements.iter())
            .map(|&e| vol[e as usize])
            .sum::<f64>()
            / total;
        assert!(
            (0.25..=0.40).contains(&gg),
            "{res}: GG is {gg} of the volume"
        );
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        let z = [0.0, 0.0, 1.0];
        let al = |name: &str, axis| mean_alignment(mesh, &vol, name, axis);
        assert!(al("GGA", z) > 0.85, "GGA {}", al("GGA", z));
        assert!(al("GGP", x) > 0.8, "GGP {}", al("GGP", x));
        assert!(al("TRANS", y) > 0.999, "TRANS {}", al("TRANS", y));
        assert!(al("VERT", z) > 0.7, "VERT {}", al("VERT", z));
        assert!(al("SL", x) > 0.6, "SL {}", al("SL", x));
        assert!(al("IL", x) > 0.85, "IL {}", al("IL", x));
        assert!(al("GH", x) > 0.95, "GH {}", al("GH", x));
        assert!(al("MH", y) > 0.9, "MH {}", al("MH", y));
        assert!(al("HG", z) > 0.6, "HG {}", al("HG", z));
        // GG fibres radiate from the mental spine: front-low of every element.
        let spine_x = tongue::MENTAL_SPINE_X_CM * 0.01;
        for name in ["GGA", "GGM", "GGP"] {
            let m = mesh.muscle(name).unwrap();
            for (k, &e) in m.elements.iter().enumerate() {
                let c = mesh.element_centroid(e as usize);
                let a = m.fibres[k];
                assert!(
                    a[2] >= -0.2 && c[1].abs() < 0.01,
                    "{name} element {e}: {a:?} at {c:?}"
                );
                assert!(c[0] < spine_x + 0.012, "{name} reaches into the tip: {c:?}");
            }
        }
        // GGP is behind GGM, which is behind GGA (mean x of the element centroids).
        let mean_x = |name: &str| {
            let m = mesh.muscle(name).unwrap();
            m.elements
                .iter()
                .map(|&e| mesh.element_centroid(e as usize)[0])
                .sum::<f64>()
                / m.elements.len() as f64
        };
        assert!(mean_x("GGP") < mean_x("GGM") && mean_x("GGM") < mean_x("GGA"));
        // SL above IL; GH and MH lowest.
        let mean_z = |name: &str| {
            let m = mesh.muscle(name).unwrap();
            m.elements
                .iter()
                .map(|&e| mesh.element_centroid(e as usize)[2])
                .sum::<f64>()
                / m.elements.len() as f64
        };
        assert!(mean_z("SL") > mean_z("VERT") && mean_z("VERT") > mean_z("IL"));
        assert!(mean_z("IL") > mean_z("MH") && mean_z("IL") > mean_z("GH"));
        // STY fibres point away from the styloid (behind, lateral, high): forward.
        let sty = mesh.muscle("STY").unwrap();
        for (k, &e) in sty.elements.iter().enumerate() {
            let a = sty.fibres[k];
            let c = mesh.element_centroid(e as usize);
            assert!(
                a[0] > 0.0 && a[1] * c[1] < 0.0 && a[2] < 0.0,
                "STY {a:?} at {c:?}"
            );
        }
        // TRANS and VERT share the upper body; all of TRANS is under SL.
        assert_eq!(
            mesh.muscle("TRANS").unwrap().elements,
            mesh.muscle("VERT").unwrap().elements
        );
    }
}

#[test]
fn node_sets_at_the_insertions() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let l = tongue::landmarks(mesh);
        let (lo, hi) = mesh.bounding_box();
        for (name, front) in [("hyoid", false), ("mandible", true)] {
            let set = mesh
                .node_sets
                .get(name)
                .unwrap_or_else(|| panic!("no node set {name}"));
            assert!(set.len() >= 5, "{res}: {name} has {} nodes", set.len());
            for &n in set {
                let p = mesh.nodes[n as usize];
                assert!(
                    p[2] < lo[2] + 0.35 * (hi[2] - lo[2]),
                    "{name} node {p:?} is not low"
                );
                let x = (p[0] - lo[0]) / (hi[0] - lo[0]);
                if front {
                    assert!((0.55..0.8).contains(&x), "{name} node {p:?}");
                } else {
                    assert!(x < 0.3, "{name} node {p:?}");
                }
            }
            for lm in [l.tip, l.blade, l.dorsum, l.root] {
                assert!(!set.contains(&(lm as u32)), "{name} holds a landmark");
            }
        }
    }
}

/// The sublingual underside: base nodes from the mental spine forward to
/// where the free tongue begins (1.6 cm behind the tip), across the whole
/// width, outside the spine's set, and no landmark among them; every base
/// node in that band belongs to it.
#[test]
fn the_sublingual_underside_is_held_back_from_the_free_tongue() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let l = tongue::landmarks(mesh);
        let set: HashSet<u32> = mesh.node_sets["sublingual"].iter().copied().collect();
        let spine: HashSet<u32> = mesh.node_sets["mandible"].iter().copied().collect();
        let spine_x = tongue::MENTAL_SPINE_X_CM * 0.01;
        let free_x = mesh.nodes[l.tip][0] - tongue::FREE_TONGUE_CM * 0.01;
        assert!((free_x - 0.0335).abs() < 1e-9, "{free_x}");
        let (lo, hi) = mesh.bounding_box();
        let mut width = (f64::MAX, f64::MIN);
        for &n in &set {
            let p = mesh.nodes[n as usize];
            assert!(!spine.contains(&n), "{res}: node {n} is also the spine's");
            assert!(p[0] > spine_x && p[0] <= free_x + 1e-12, "{res}: {p:?}");
            assert!(
                p[2] < lo[2] + 0.3 * (hi[2] - lo[2]),
                "{res}: {p:?} is not low"
            );
            width = (width.0.min(p[1]), width.1.max(p[1]));
        }
        assert!(set.len() >= 10, "{res}: {} nodes", set.len());
        // Across the whole width: mirror-symmetric, and out to the base's
        // lateral edges (the base is 87% of the section's width; 80% of
        // the widest node in the same band is asked).
        for &n in &set {
            let p = mesh.nodes[n as usize];
            let mirror = mesh
                .nodes
                .iter()
                .position(|q| q[0] == p[0] && q[1] == -p[1] && q[2] == p[2]);
            assert!(
                mirror.is_some_and(|m| set.contains(&(m as u32))),
                "{res}: {p:?}"
            );
        }
        let band = mesh
            .nodes
            .iter()
            .filter(|p| p[0] > spine_x && p[0] <= free_x)
            .fold(0.0f64, |w, p| w.max(p[1]));
        assert!(width.1 >= 0.8 * band, "{res}: {} of {band}", width.1);
        assert_eq!(width.0, -width.1);
        for lm in [l.tip, l.blade, l.dorsum, l.root] {
            assert!(!set.contains(&(lm as u32)));
        }
        // Nothing in the band on the base is left out: every mid-sagittal
        // node on the lower outline between the spine and the free tongue.
        let outline = glossa::mesh::outline::SagittalOutline::of_mesh(mesh, &mesh.nodes, 0.0);
        let mut on_base = 0;
        for (n, p) in mesh.nodes.iter().enumerate() {
            let in_band = p[1] == 0.0 && p[0] > spine_x && p[0] <= free_x;
            if in_band && (outline.lower(p[0]).unwrap() - p[2]).abs() < 1e-9 {
                on_base += 1;
                let n = n as u32;
                assert!(set.contains(&n) || spine.contains(&n), "{res}: {p:?}");
            }
        }
        assert!(on_base >= 2, "{res}: {on_base} mid-sagittal base nodes");
        assert!(tongue::FIXED_SETS.contains(&"sublingual"));
    }
}

#[test]
fn mylohyoid_lines_and_styloglossus_insertions() {
    for res in Resolution::ALL {
        let m = model(res);
        let mesh = &m.mesh;
        let hyoid: HashSet<u32> = mesh.node_sets["hyoid"].iter().copied().collect();
        let spine_x = tongue::MENTAL_SPINE_X_CM * 0.01;
        // Two lateral lines along the base, one per side, between the
        // hyoid seat and the mental spine, disjoint from the hyoid set.
        let line = &mesh.node_sets["mylohyoid_line"];
        let (lo, hi) = mesh.bounding_box();
        let mut sides = [0usize; 2];
        for &n in line {
            let p = mesh.nodes[n as usize];
            assert!(!hyoid.contains(&n));
            assert!(p[2] < lo[2] + 0.35 * (hi[2] - lo[2]), "{p:?} is not low");
            assert!(p[0] <= spine_x + 0.0071 && p[0] > lo[0] + 0.01, "{p:?}");
            sides[usize::from(p[1] < 0.0)] += 1;
        }
        assert_eq!(sides[0], sides[1]);
        assert!(sides[0] >= 4, "{res}: {sides:?}");
        // One anchor per styloid, on its own side, pulling nodes of STY.
        assert_eq!(m.anchors.len(), 2);
        let sty = mesh.muscle("STY").unwrap();
        let sty_nodes: HashSet<u32> = sty
            .elements
            .iter()
            .flat_map(|&e| mesh.elements[e as usize])
            .collect();
        for a in &m.anchors {
            assert_eq!(a.muscle.muscle, glossa::muscle_names::Muscle::STY);
            assert!(a.max_force_n > 5.0 && a.max_force_n < 20.0);
            let set = &mesh.node_sets[&a.node_set];
            assert!(set.len() >= 8, "{res}: {} has {}", a.node_set, set.len());
            for &n in set {
                let p = mesh.nodes[n as usize];
                assert!(sty_nodes.contains(&n));
                assert!(p[1] * a.position_m[1] > 0.0, "{p:?} on the wrong side");
                // The styloid is behind, above and lateral of its insertion.
                assert!(a.position_m[0] < p[0] - 0.01 && a.position_m[2] > p[2] + 0.01);
                assert!(a.position_m[1].abs() > p[1].abs());
            }
        }
        // The mirrored pair.
        let (l, r) = (&m.anchors[0], &m.anchors[1]);
        assert_eq!(l.position_m[1], -r.position_m[1]);
        assert_eq!(
            mesh.node_sets[&l.node_set].len(),
            mesh.node_sets[&r.node_set].len()
        );
    }
}

#[test]
fn obstacles_are_clear_of_the_tongue_at_rest() {
    for res in Resolution::ALL {
        let m = model(res);
        let names: Vec<&str> = m.obstacles.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, OBSTACLE_NAMES);
        for o in &m.obstacles {
            o.validate("test").unwrap();
            assert!(o.thickness >= 0.01 && o.thickness <= 0.02);
            let mut smallest = f64::INFINITY;
            for (i, p) in m.mesh.nodes.iter().enumerate() {
                let (d, _) = o.signed_distance(*p);
                assert!(
                    d > 0.0,
                    "{res}: node {i} at {p:?} is {d} m inside {}",
                    o.name
                );
                smallest = smallest.min(d);
            }
            // Close enough to matter: a few millimetres to about a centimetre.
            assert!(
                smallest > 0.003 && smallest < 0.012,
                "{}: gap {smallest}",
                o.name
            );
        }
        // The pharyngeal wall is behind the root, the palate above the dorsum.
        let l = tongue::landmarks(&m.mesh);
        let pharynx = &m.obstacles[2];
        let (d, n) = pharynx.signed_distance(m.mesh.nodes[l.root]);
        assert!(d < 0.012 && n[0] > 0.9, "pharynx {d} {n:?}");
        let (d, n) = m.obstacles[0].signed_distance(m.mesh.nodes[l.dorsum]);
        assert!(d < 0.012 && n[2] < -0.9, "palate {d} {n:?}");
    }
}

#[test]
fn landmarks_are_where_they_should_be() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let l = tongue::landmarks(mesh);
        let p = |i: usize| mesh.nodes[i];
        let (lo, hi) = mesh.bounding_box();
        assert_eq!(p(l.tip)[0], hi[0], "the tip is the most anterior node");
        assert_eq!(p(l.root)[0], lo[0], "the root is the most posterior node");
        assert_eq!(p(l.dorsum)[2], hi[2], "the dorsum is the highest node");
        for i in [l.tip, l.blade, l.dorsum, l.root] {
            assert_eq!(p(i)[1], 0.0, "landmarks lie on the mid-sagittal plane");
        }
        assert!(
            p(l.root)[0] < p(l.dorsum)[0]
                && p(l.dorsum)[0] < p(l.blade)[0]
                && p(l.blade)[0] < p(l.tip)[0]
        );
        assert!(p(l.blade)[2] > p(l.tip)[2] && p(l.blade)[2] < p(l.dorsum)[2]);
        assert_eq!(p(l.left_side)[1], hi[1]);
        assert_eq!(p(l.right_side)[1], lo[1]);
        assert_eq!(p(l.right_side)[1], -p(l.left_side)[1]);
        assert_eq!(p(l.right_side)[0], p(l.left_side)[0]);
        // The widest point is in the palatal region, not at the root or tip.
        let x = (p(l.left_side)[0] - lo[0]) / (hi[0] - lo[0]);
        assert!((0.3..0.7).contains(&x), "widest at {x}");
    }
}

/// The summary's outline stations lie on the dorsal surface at rest, in
/// order from the top of the dorsum to the front, and the rest outline
/// passes through the landmark nodes it is measured over.
#[test]
fn outline_stations_lie_on_the_dorsal_surface() {
    for res in Resolution::ALL {
        let mesh = &model(res).mesh;
        let l = tongue::landmarks(mesh);
        let p = |i: usize| mesh.nodes[i];
        let st = glossa::output::outline_stations(mesh);
        let names: Vec<&str> = st.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(names, ["dorsum", "palatal", "blade", "front"]);
        assert!(
            st.windows(2).all(|w| w[0].1 < w[1].1),
            "stations in x order"
        );
        let (_, xd, zd) = st[0];
        let (_, xb, zb) = st[2];
        assert_eq!((xd, xb), (p(l.dorsum)[0], p(l.blade)[0]));
        assert!((zd - p(l.dorsum)[2]).abs() < 1e-12, "{zd} at the dorsum");
        assert!((zb - p(l.blade)[2]).abs() < 1e-12, "{zb} at the blade");
        let (_, _, zp) = st[1];
        let (_, _, zf) = st[3];
        assert!(zp < zd && zp > zb, "palatal {zp}");
        assert!(zf < zb && zf > p(l.tip)[2], "front {zf}");
    }
}

#[test]
fn resolution_names() {
    assert_eq!(Resolution::parse("FULL"), Some(Resolution::Full));
    assert_eq!("coarse".parse::<Resolution>().unwrap(), Resolution::Coarse);
    assert!(Resolution::parse("fine").is_none());
    assert_eq!(Resolution::Full.file_name(), "tongue_full.vtu");
}

fn shipped() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("meshes")
}

#[test]
fn shipped_files_are_what_generate_produces() {
    for res in Resolution::ALL {
        let path = shipped().join(res.file_name());
        let read = glossa::mesh::vtu::read_mesh(&path).unwrap();
        let m = model(res);
        assert_eq!(
            read.nodes,
            m.mesh.nodes,
            "{}: nodes differ; regenerate meshes/ with `glossa mesh tongue --out meshes`",
            path.display()
        );
        assert_eq!(read.elements, m.mesh.elements);
        assert_eq!(read.node_ids, m.mesh.node_ids);
        assert_eq!(read.element_ids, m.mesh.element_ids);
        assert_eq!(read.node_sets, m.mesh.node_sets);
        // Reading validates, and validation renormalises fibres (last bit).
        assert_eq!(read.muscles.len(), m.mesh.muscles.len());
        for (a, b) in read.muscles.iter().zip(&m.mesh.muscles) {
            assert_eq!((a.name, &a.elements), (b.name, &b.elements));
            for (p, q) in a.fibres.iter().zip(&b.fibres) {
                assert!(
                    (0..3).all(|k| (p[k] - q[k]).abs() < 1e-15),
                    "{}: {p:?} vs {q:?}",
                    a.name
                );
            }
        }
    }
    let m = model(Resolution::Full);
    for o in &m.obstacles {
        let path = shipped().join(format!("{}.obj", o.name));
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            text,
            o.to_obj(),
            "{} differs; regenerate meshes/ with `glossa mesh tongue --out meshes`",
            path.display()
        );
    }
}

#[test]
fn write_default_set_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    tongue::write_default_set(dir.path()).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want: Vec<String> = OBSTACLE_NAMES.iter().map(|n| format!("{n}.obj")).collect();
    want.push("tongue_coarse.vtu".into());
    want.push("tongue_full.vtu".into());
    want.sort();
    assert_eq!(names, want);
    for f in &names {
        let a = std::fs::read(dir.path().join(f)).unwrap();
        let b = std::fs::read(shipped().join(f)).unwrap();
        assert!(
            a == b,
            "{f}: meshes/ is stale (rerun `glossa mesh tongue --out meshes`)"
        );
    }
}
