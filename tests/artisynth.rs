//! The ArtiSynth tongue (../shared/data/artisynth-tongue) driven by GGP:
//! the genioglossus posterior pulls the tongue body forward and lifts the
//! dorsum and the outline of its anterior part, as on glossa's own tongue
//! (the chapter, section 3.4). Skipped,
//! loudly, when the data folder is absent.

mod common;

use glossa::scenario::Scenario;

#[test]
fn ggp_moves_the_artisynth_tongue_forward_and_up() {
    let dir = glossa::scenario::artisynth_dir();
    if !dir.join("tongue.node").exists() {
        common::skip_without_data("ggp_moves_the_artisynth_tongue_forward_and_up", &dir);
        return;
    }
    let out = tempfile::tempdir().unwrap();
    let mut s = Scenario::single_muscle("artisynth", "GGP", 0.1, 0.3).unwrap();
    assert_eq!(s.mesh.elements.len(), 740);
    assert_eq!(s.mesh.muscles.len(), 21);
    s.output.dir = out.path().join("artisynth_ggp");
    s.output.frames = false;
    let summary =
        glossa::run::simulate::run_scenario(&s, &glossa::run::Backend::Cpu, &mut |_| {}).unwrap();
    let l = &summary.landmarks;
    println!(
        "ArtiSynth GGP landmarks (mm): {:?}",
        l.iter()
            .map(|(k, v)| (k, v.map(|x| (x * 1e4).round() / 10.0)))
            .collect::<Vec<_>>()
    );
    // The body goes forward (+x in the head frame) ...
    assert!(l["root"][0] > 1e-3, "root x {}", l["root"][0]);
    assert!(l["dorsum"][0] > 1e-3, "dorsum x {}", l["dorsum"][0]);
    // ... and the dorsum rises.
    assert!(l["dorsum"][2] > 0.5e-3, "dorsum z {}", l["dorsum"][2]);
    // The outline stands higher over the palatal region, the blade and the
    // front (the anterior part, as the chapter has it), though the blade
    // and tip points themselves go down.
    for k in ["palatal", "blade", "front"] {
        let c = summary.outline[k].change_m.unwrap();
        assert!(c > 0.5e-3, "outline over the {k}: {:.2} mm", c * 1e3);
    }
    assert!(
        summary.volume.max_abs_change < 0.01,
        "volume change {}",
        summary.volume.max_abs_change
    );
}
