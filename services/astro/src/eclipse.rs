//! TODO(owner): module eclipse.
