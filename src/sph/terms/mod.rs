//! One file per SPH term, each named after its method and paper. The functions here act on one
//! particle or one pair; backends schedule them over all particles (the WGSL twins carry the same
//! names).

pub mod collision_shakibaeinia2012;
pub mod mutual_friction_tsuzuki2021;
pub mod pressure_hu_adams2006;
pub mod pressure_interpolant_imoto2019;
pub mod riemann_zhang2017;
pub mod rotational_viscosity_tsuzuki2021;
pub mod surface_tension_hu_adams2006;
pub mod tait;
pub mod thermomechanical_tsuzuki2021;
pub mod transport_velocity_adami2013;
pub mod viscosity_morris1997;
pub mod walls_adami2012;
