//! The Total Lagrangian 8-node hexahedron.
//!
//! glossa integrates each hexahedron at one point (its centroid) with the
//! uniform-strain gradient of Flanagan & Belytschko (1981), and stabilises the
//! four zero-energy hourglass modes with a stiffness proportional to the
//! shear modulus, as TLED does (Joldes, Wittek & Miller 2009). The
//! hourglass stiffness is a tensor, K_hg = (32/5) mu V sum_a B_a (x) B_a,
//! which makes a rectangular element of any aspect ratio exact in pure
//! bending of an incompressible beam (the derivation is at
//! [`crate::solver::model::HOURGLASS_BENDING_FACTOR`]); a scalar stiffness
//! would be exact for one aspect ratio only. Why this element and not full
//! 2x2x2 integration:
//!
//! - Near incompressibility: with a single volumetric sample per element the
//!   volumetric constraint count equals the element count (as for mean
//!   dilatation), so the element does not lock; 2x2x2 full integration
//!   imposes eight constraints per element and locks.
//! - Cost: one stress evaluation per element instead of eight, which is what
//!   makes thousands of activation patterns affordable, on the CPU and on GPUs.
//! - Hourglass modes are isochoric to first order, so stabilising them with
//!   the shear modulus (not the bulk modulus) adds no volumetric stiffness.
//!
//! The price is that the stabilisation, not the material law, holds
//! whatever part of the shape lies in the hourglass modes. Each element
//! reports the energy of its hourglass springs, 1/2 sum_k q_k . K_hg q_k
//! (`ElementOutput::hourglass_energy`), and a run reports that energy's
//! share of the strain energy (`Summary::hourglass`); one-point elements
//! are usually trusted while the share stays under a tenth. With this
//! stiffness the share is not all error: an element bent within itself
//! stores its bending energy in these springs, rightly for a rectangle of
//! linear material in pure bending. But the springs are linear, with the
//! shear modulus at rest, so where the share is large the answer rests on
//! that calibration rather than on the Yeoh and fibre laws, and a finer
//! mesh, which bends across elements instead, is the check.
//!
//! The passes never form the hourglass shape vectors gamma_k = h_k / 8 -
//! B (h_k . X) / 8. They keep each element's hourglass moments
//! d_k = (h_k . X) / 8 ([`hex8::hourglass_moments`]) and write the modes
//! as q_k = (h_k . u) / 8 - (F - I) d_k. The h_k are +-1 patterns, so the
//! modes and their forces become signed sums of nodal vectors, the part
//! along B joins the stress term, and an element stores 12 numbers for its
//! hourglass modes instead of 32 (the test
//! `hourglass_forces_equal_the_shape_vector_form` checks the two forms).
//!
//! Node order is that of VTK and Abaqus C3D8: nodes 0-3 on the face
//! zeta = -1, counter-clockwise seen from +zeta, nodes 4-7 above them.

pub mod hex8;
