//! TODO(owner): module constants.
