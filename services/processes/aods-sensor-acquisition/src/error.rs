//! The process's one error enum.

/// Why `aods-sensor-acquisition` stopped (or refused to start).
#[derive(Debug, thiserror::Error)]
pub enum AcquisitionServiceError {
    /// The bus plumbing failed.
    #[error(transparent)]
    Bus(#[from] bus::BusError),
    /// The scenario could not be loaded or was refused.
    #[error("scenario: {0}")]
    Scenario(#[from] mission::MissionError),
    /// The acquisition step's configuration was refused.
    #[error("acquisition: {0}")]
    Acquisition(#[from] acquisition::AcquisitionError),
    /// A replay file line could not be parsed.
    #[error("replay line {line}: {reason}")]
    Replay {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The replay file could not be read.
    #[error("replay file: {0}")]
    Io(String),
    /// The `linux` device backend's configuration was refused (no device configured).
    #[error("devices: {0}")]
    Devices(String),
}
