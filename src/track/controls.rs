//! The inverse's unknowns: one activation (or, with the
//! `activation_dynamics` effect, one excitation) per free muscle, in
//! [0, 1], and with the `hyoid` effect the hyoid seat's translation along
//! x and z, in mm within +/- `max_mm`.
//!
//! A free muscle named without a side (`GGP`) drives both sides' channels
//! together when the file is `paired` (the default) and is split into
//! `GGP_L` and `GGP_R` otherwise; a sided name (`GGP_L`) drives that side.

use crate::model::Model;
use crate::muscle_names::{MuscleName, Side};

/// What a control moves.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlKind {
    /// The activation of these channels of the model (indices into
    /// [`Model::channels`]).
    Muscle { channels: Vec<usize> },
    /// The hyoid seat's translation along this axis (0: x, 2: z), mm.
    Hyoid { axis: usize },
}

/// One unknown of the inverse.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    pub name: String,
    pub kind: ControlKind,
    pub lower: f64,
    pub upper: f64,
}

impl Control {
    pub fn is_muscle(&self) -> bool {
        matches!(self.kind, ControlKind::Muscle { .. })
    }
}

/// The controls of `muscles` on `model`, then the hyoid's two when
/// `hyoid_max_mm` is given. The message names a muscle the model lacks.
pub fn controls(
    model: &Model,
    muscles: &[String],
    paired: bool,
    hyoid_max_mm: Option<f64>,
) -> Result<Vec<Control>, String> {
    let mut out: Vec<Control> = Vec::new();
    for m in muscles {
        let name = MuscleName::parse(m).ok_or_else(|| format!("unknown muscle '{m}'"))?;
        let addressed: Vec<usize> = model
            .channels
            .iter()
            .enumerate()
            .filter(|(_, ch)| {
                let side_ok = match (name.side, ch.side) {
                    (Some(a), Some(b)) => a == b,
                    _ => true,
                };
                name.addresses(&ch.set) && side_ok
            })
            .map(|(i, _)| i)
            .collect();
        if addressed.is_empty() {
            return Err(format!(
                "muscle {name}: the model has no such muscle set (it has: {})",
                model
                    .muscle_sets
                    .iter()
                    .map(|(n, _)| n.to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
        }
        let muscle = |name: String, channels: Vec<usize>| Control {
            name,
            kind: ControlKind::Muscle { channels },
            lower: 0.0,
            upper: 1.0,
        };
        if paired || name.side.is_some() {
            out.push(muscle(name.to_string(), addressed));
            continue;
        }
        let side_of = |i: usize| model.channels[i].side.or(model.channels[i].set.side);
        for (suffix, side) in [
            ("_L", Some(Side::Left)),
            ("_R", Some(Side::Right)),
            ("", None),
        ] {
            let chans: Vec<usize> = addressed
                .iter()
                .copied()
                .filter(|&i| side_of(i) == side)
                .collect();
            if !chans.is_empty() {
                out.push(muscle(format!("{name}{suffix}"), chans));
            }
        }
    }
    for (i, c) in out.iter().enumerate() {
        if out[..i].iter().any(|d| d.name == c.name) {
            return Err(format!("muscle {} is listed twice", c.name));
        }
    }
    if let Some(max) = hyoid_max_mm {
        for (axis, name) in [(0, "hyoid_x_mm"), (2, "hyoid_z_mm")] {
            out.push(Control {
                name: name.into(),
                kind: ControlKind::Hyoid { axis },
                lower: -max,
                upper: max,
            });
        }
    }
    Ok(out)
}

/// The activation of each channel of `model` for the muscle controls'
/// values `x` (channels no control drives stay at 0).
pub fn channel_levels(model: &Model, controls: &[Control], x: &[f64]) -> Vec<f64> {
    let mut levels = vec![0.0; model.channels.len()];
    for (c, v) in controls.iter().zip(x) {
        if let ControlKind::Muscle { channels } = &c.kind {
            for &k in channels {
                levels[k] = v.clamp(0.0, 1.0);
            }
        }
    }
    levels
}

/// The hyoid translation (x, z), mm, of the controls' values `x` (zero
/// without hyoid controls).
pub fn hyoid_mm(controls: &[Control], x: &[f64]) -> [f64; 2] {
    let mut h = [0.0, 0.0];
    for (c, v) in controls.iter().zip(x) {
        if let ControlKind::Hyoid { axis } = c.kind {
            h[if axis == 0 { 0 } else { 1 }] = *v;
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coarse() -> Model {
        let t = crate::mesh::tongue::generate(crate::mesh::tongue::Resolution::Coarse);
        let config = crate::model::ModelConfig::for_tongue(&t);
        Model::new(&t.mesh, &config).unwrap()
    }

    #[test]
    fn paired_muscles_drive_both_sides_and_unpaired_split() {
        let model = coarse();
        let all: Vec<String> = super::super::file::MUSCLES
            .iter()
            .map(|s| s.to_string())
            .collect();
        let paired = controls(&model, &all, true, None).unwrap();
        assert_eq!(paired.len(), 11);
        let driven: usize = paired
            .iter()
            .map(|c| match &c.kind {
                ControlKind::Muscle { channels } => channels.len(),
                _ => 0,
            })
            .sum();
        assert_eq!(
            driven,
            model.channels.len(),
            "every channel has one control"
        );
        let unpaired = controls(&model, &all, false, Some(5.0)).unwrap();
        assert!(unpaired.iter().any(|c| c.name == "GGP_L"));
        assert!(unpaired.iter().any(|c| c.name == "GGP_R"));
        assert_eq!(unpaired.last().unwrap().name, "hyoid_z_mm");
        assert_eq!(unpaired.last().unwrap().lower, -5.0);
        let twice = controls(&model, &["GGP".into(), "ggp".into()], true, None).unwrap_err();
        assert!(twice.contains("twice"), "{twice}");
    }
}
