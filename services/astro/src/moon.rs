//! TODO(owner): module moon.
