//! Atmospheric density models: the 1976 U.S. Standard Atmosphere (the filters' model) and the
//! solar-activity dependent Harris-Priester model (the simulator's truth), so that the filter
//! never flies the truth's model.

mod us76;

pub use us76::us76_density;
