//! The element constants in groups of eight elements, structure of
//! arrays: what the CPU's lane passes
//! ([`crate::backend::cpu::passes::element_forces::simd`]) load as whole
//! registers instead of gathering them element by element.
//!
//! Group g holds elements 8 g .. 8 g + 8, value i of each array being
//! element 8 g + i's (the last group padded with zeros). A pass on fewer
//! lanes (4 or 2) reads part of a group: its groups start at multiples of
//! its width, which divides 8.

use super::Model;
use std::sync::Arc;

/// Elements per group.
pub const GROUP: usize = 8;

/// One group's constants, lane by lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroupConstants {
    /// The uniform-strain gradients B_a: `gradients[a][component][lane]`.
    pub gradients: [[[f64; GROUP]; 3]; 8],
    /// The hourglass moments d_k: `hourglass_moments[k][component][lane]`.
    pub hourglass_moments: [[[f64; GROUP]; 3]; 4],
    /// The hourglass stiffness [xx, yy, zz, xy, yz, zx] per lane, N/m.
    pub hourglass_stiffness: [[f64; GROUP]; 6],
    /// Reference volumes, m^3.
    pub volumes: [f64; GROUP],
}

/// Every group of a model, shared by its clones (a tracking's perturbed
/// runs clone the model many times).
#[derive(Clone, Debug, Default)]
pub struct ElementGroups(pub Arc<[GroupConstants]>);

impl ElementGroups {
    /// The groups of `model`'s gradients, hourglass moments and
    /// stiffnesses and volumes (as they are now: [`Model::new`] builds
    /// them once; a model whose arrays change must build them again).
    pub fn new(model: &Model) -> ElementGroups {
        let n = model.n_elements;
        let groups = (0..n.div_ceil(GROUP))
            .map(|g| {
                let mut c = GroupConstants {
                    gradients: [[[0.0; GROUP]; 3]; 8],
                    hourglass_moments: [[[0.0; GROUP]; 3]; 4],
                    hourglass_stiffness: [[0.0; GROUP]; 6],
                    volumes: [0.0; GROUP],
                };
                for i in (0..GROUP).filter(|i| g * GROUP + i < n) {
                    let e = g * GROUP + i;
                    for a in 0..8 {
                        for x in 0..3 {
                            c.gradients[a][x][i] = model.gradients[e][a][x];
                        }
                    }
                    for k in 0..4 {
                        for x in 0..3 {
                            c.hourglass_moments[k][x][i] = model.hourglass_moments[e][k][x];
                        }
                    }
                    for x in 0..6 {
                        c.hourglass_stiffness[x][i] = model.hourglass_stiffness[e][x];
                    }
                    c.volumes[i] = model.volumes[e];
                }
                c
            })
            .collect();
        ElementGroups(groups)
    }

    /// Whether these are the groups of a model of `n_elements` elements.
    pub fn covers(&self, n_elements: usize) -> bool {
        self.0.len() == n_elements.div_ceil(GROUP)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tongue::{generate, Resolution};
    use crate::model::ModelConfig;

    #[test]
    fn each_lane_holds_its_elements_constants() {
        let tongue = generate(Resolution::Coarse);
        let model = Model::new(&tongue.mesh, &ModelConfig::for_tongue(&tongue)).unwrap();
        let groups = &model.element_groups;
        assert!(groups.covers(model.n_elements));
        assert_ne!(model.n_elements % GROUP, 0, "a padded last group is tested");
        for e in 0..model.n_elements {
            let (c, i) = (&groups.0[e / GROUP], e % GROUP);
            for a in 0..8 {
                assert_eq!(
                    model.gradients[e][a],
                    [0, 1, 2].map(|x| c.gradients[a][x][i])
                );
            }
            for k in 0..4 {
                assert_eq!(
                    model.hourglass_moments[e][k],
                    [0, 1, 2].map(|x| c.hourglass_moments[k][x][i])
                );
            }
            assert_eq!(
                model.hourglass_stiffness[e],
                std::array::from_fn(|x| c.hourglass_stiffness[x][i])
            );
            assert_eq!(model.volumes[e], c.volumes[i]);
        }
    }
}
