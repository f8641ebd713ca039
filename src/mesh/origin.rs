//! External origins of muscles: the points outside the mesh that some
//! muscles pull from (the styloid processes for the styloglossus). A mesh
//! or a scenario describes them; [`crate::terms::anchors`] turns them into
//! forces.

use crate::muscle_names::MuscleName;

/// An external origin of a muscle, as a mesh or scenario describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct AnchorSpec {
    /// The muscle whose activation drives the anchor: a set of the mesh,
    /// with a side for a paired set (`STY_L`). A side-less name of a paired
    /// set takes the channel of the anchor's side (y >= 0: left), as the
    /// fibres of an element take the side of its centroid.
    pub muscle: MuscleName,
    /// The fixed anchor point, m, in the mesh's frame.
    pub position_m: [f64; 3],
    /// The node set of the mesh that holds the insertion nodes.
    pub node_set: String,
    /// Maximal (tetanic, optimal-length) force of this anchor, N.
    pub max_force_n: f64,
}
