//! Atmospheric density models: the 1976 U.S. Standard Atmosphere (the filters' model) and the
//! Harris-Priester model with its diurnal bulge (the simulator's truth), so that the filter
//! never flies the truth's model.

mod harris_priester;
mod us76;

pub use harris_priester::HarrisPriester;
pub use us76::{us76_density, us76_is_prepared, us76_prepare};
