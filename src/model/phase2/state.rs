//! Phase II's state vector: its layout, the names of its components and of the
//! unilateral constraints.

use nalgebra::SVector;

/// State vector length.
pub const N: usize = 13;
/// State vector of phase II.
pub type Y = SVector<f64, N>;
pub const SF: usize = 0;
pub const VF: usize = 1;
pub const SS: usize = 2;
pub const VS: usize = 3;
pub const RS: usize = 4;
pub const US: usize = 5;
pub const SC: usize = 6;
pub const VC: usize = 7;
pub const RC: usize = 8;
pub const UC: usize = 9;
pub const GAM: usize = 10;
pub const H: usize = 11;
pub const R: usize = 12;
/// Names of the state components, for error messages.
pub const STATE_NAMES: [&str; N] = [
    "forebody position s_f",
    "forebody velocity v_f",
    "skirt position s_s",
    "skirt velocity v_s",
    "skirt radius R_s",
    "skirt radial velocity u_s",
    "canopy position s_c",
    "canopy velocity v_c",
    "canopy radius R_c",
    "canopy radial velocity u_c",
    "flight path angle gamma",
    "altitude h",
    "downrange r",
];

/// Unilateral constraints: over-inflation, skirt floor, crown limit.
pub const C_OVER: usize = 0;
pub const C_FLOOR: usize = 1;
pub const C_CROWN: usize = 2;
/// Names of the constraints, as recorded in `constraint_engaged` events.
pub const CONSTRAINT_NAMES: [&str; 3] = ["over-inflation", "skirt floor", "crown limit"];
