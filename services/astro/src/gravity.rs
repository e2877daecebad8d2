//! TODO(owner): module gravity.
