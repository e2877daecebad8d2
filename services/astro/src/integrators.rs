//! TODO(owner): module integrators.
