//! The US76 density table (a few milliseconds to integrate) is built when a force model with
//! US76 drag is constructed, not inside the first filter step that evaluates drag.
//!
//! Its own test binary, with a single test: a fresh process in which nothing has evaluated
//! US76 above 86 km before, so the first assertion can only hold if the table is still absent.

use astro::atmosphere;
use astro::forces::{ForceModel, parse_force_list};

#[test]
fn force_model_with_us76_drag_builds_the_table() {
    assert!(!atmosphere::us76_is_prepared());
    // Neither a model without drag nor one with Harris-Priester drag builds it.
    ForceModel::new(&parse_force_list("egm96:8,sun").expect("valid")).expect("valid");
    ForceModel::new(&parse_force_list("egm96:8,drag:hp:150").expect("valid")).expect("valid");
    assert!(!atmosphere::us76_is_prepared());
    ForceModel::new(&parse_force_list("egm96:8,drag").expect("valid")).expect("valid");
    assert!(atmosphere::us76_is_prepared());
}
