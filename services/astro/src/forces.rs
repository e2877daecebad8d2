//! TODO(owner): module forces.
