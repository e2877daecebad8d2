//! TODO(owner): module frames.
