//! TODO(owner): module sun.
