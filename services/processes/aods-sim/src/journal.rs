//! The simulator's rail journal: what a restarted simulator needs to rebuild its world.
//!
//! The world is deterministic given the scenario, the seed and the GPS power-rail commands it
//! obeyed (`sim::world::World::set_gps_power` before each step). So the simulator writes one
//! byte per step, the rail command it applied at that step (0 none, 1 off, 2 on), appended to
//! a file in the service's checkpoint store (`bus::checkpoint::store_dir`). A restarted
//! simulator replays the world from the epoch through the journal up to the step where the
//! run stands (`bus::StageShell::run_driver` finds it from the consumers' markers), without
//! publishing, and drives on from there: the same world, sample for sample.
//!
//! Layout: the magic `AODSRAIL`, the seed (u64 LE) and the epoch (TAI ns, i64 LE), then the
//! bytes. A one-byte append cannot tear; a journal of another run (seed or epoch) is refused.

use std::fs::{File, OpenOptions};
use std::io::{Read as _, Write as _};
use std::os::unix::fs::OpenOptionsExt as _;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"AODSRAIL";
const HEADER_LEN: usize = 24;

/// Why the journal cannot be written or replayed.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// Reading or writing the file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not this run's journal, or does not reach the step the run stands at.
    #[error("{}: {reason}", path.display())]
    Unusable {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// The rail command applied at a step, as journalled.
pub fn code(rail: Option<bool>) -> u8 {
    match rail {
        None => 0,
        Some(false) => 1,
        Some(true) => 2,
    }
}

fn rail(code: u8) -> Option<bool> {
    match code {
        1 => Some(false),
        2 => Some(true),
        _ => None,
    }
}

/// The open journal.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
}

impl Journal {
    fn header(seed: u64, epoch_ns: i64) -> [u8; HEADER_LEN] {
        let mut h = [0u8; HEADER_LEN];
        h[..8].copy_from_slice(MAGIC);
        h[8..16].copy_from_slice(&seed.to_le_bytes());
        h[16..].copy_from_slice(&epoch_ns.to_le_bytes());
        h
    }

    fn io(path: &Path) -> impl Fn(std::io::Error) -> JournalError + '_ {
        move |source| JournalError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A new journal for a run from step 0 (an old file is replaced).
    pub fn create(path: &Path, seed: u64, epoch_ns: i64) -> Result<Journal, JournalError> {
        let mut file = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(path)
            .map_err(Self::io(path))?;
        file.write_all(&Self::header(seed, epoch_ns))
            .map_err(Self::io(path))?;
        Ok(Journal {
            path: path.to_path_buf(),
            file,
        })
    }

    /// The rail commands of steps `0..step` of this run's journal (seed and epoch checked),
    /// and the journal opened to go on at `step` (later entries, a dead predecessor's step in
    /// progress, are cut off). With `fill_gap` (real time, where the flight side went on while
    /// no simulator ran) the steps after the last journalled one are taken as "no command"
    /// (the rail as it was) and journalled so, and a missing journal is a new one (a world
    /// joining a run after its anchor); without it (lockstep, where nothing moves without the
    /// simulator) a journal shorter than `step` is refused.
    pub fn resume(
        path: &Path,
        seed: u64,
        epoch_ns: i64,
        step: u64,
        fill_gap: bool,
    ) -> Result<(Vec<Option<bool>>, Journal), JournalError> {
        let unusable = |reason: String| JournalError::Unusable {
            path: path.to_path_buf(),
            reason,
        };
        let mut bytes = Vec::new();
        match File::open(path).and_then(|mut f| f.read_to_end(&mut bytes)) {
            // Real time: a world that joins a run after its anchor has no journal yet.
            Err(e) if fill_gap && e.kind() == std::io::ErrorKind::NotFound => {
                bytes = Self::header(seed, epoch_ns).to_vec();
            }
            other => {
                other.map_err(Self::io(path))?;
            }
        }
        if bytes.len() < HEADER_LEN || bytes[..HEADER_LEN] != Self::header(seed, epoch_ns) {
            return Err(unusable(
                "not this run's journal (seed or epoch)".to_string(),
            ));
        }
        let needed = usize::try_from(step).unwrap_or(usize::MAX);
        if fill_gap && bytes.len() < HEADER_LEN + needed {
            bytes.resize(HEADER_LEN + needed, code(None));
            std::fs::write(path, &bytes).map_err(Self::io(path))?;
        }
        let entries = &bytes[HEADER_LEN..];
        if entries.len() < needed {
            return Err(unusable(format!(
                "{} steps journalled, the run stands at step {step}",
                entries.len()
            )));
        }
        let rails = entries[..needed].iter().map(|&c| rail(c)).collect();
        let file = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(Self::io(path))?;
        file.set_len((HEADER_LEN + needed) as u64)
            .map_err(Self::io(path))?;
        let mut journal = Journal {
            path: path.to_path_buf(),
            file,
        };
        use std::io::Seek as _;
        journal
            .file
            .seek(std::io::SeekFrom::End(0))
            .map_err(Self::io(path))?;
        Ok((rails, journal))
    }

    /// Appends the rail command applied at the next step.
    pub fn append(&mut self, rail: Option<bool>) -> Result<(), JournalError> {
        self.file
            .write_all(&[code(rail)])
            .map_err(Self::io(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_journal_resumes_where_it_was_and_refuses_another_run() {
        let dir = std::env::temp_dir().join(format!("aods-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("j");
        let mut j = Journal::create(&path, 7, 1_000).expect("create");
        for r in [None, Some(true), None, Some(false), None] {
            j.append(r).expect("append");
        }
        drop(j);
        let (rails, mut j) = Journal::resume(&path, 7, 1_000, 4, false).expect("resume");
        assert_eq!(rails, vec![None, Some(true), None, Some(false)]);
        j.append(Some(true)).expect("append after the cut");
        drop(j);
        let (rails, _) = Journal::resume(&path, 7, 1_000, 5, false).expect("resume");
        assert_eq!(rails[4], Some(true));
        assert!(
            Journal::resume(&path, 8, 1_000, 1, false).is_err(),
            "another seed"
        );
        assert!(
            Journal::resume(&path, 7, 1_000, 9, false).is_err(),
            "too short"
        );
        // Real time: the flight side went on for steps 5 to 8 without a simulator.
        let (rails, _) = Journal::resume(&path, 7, 1_000, 9, true).expect("gap filled");
        assert_eq!(rails.len(), 9);
        assert_eq!(rails[4..], [Some(true), None, None, None, None]);
        let (again, _) = Journal::resume(&path, 7, 1_000, 9, false).expect("journalled");
        assert_eq!(again, rails);
        // Real time: a world joining a run at step 3 without a journal starts one.
        let fresh = dir.join("new");
        assert!(
            Journal::resume(&fresh, 7, 1_000, 3, false).is_err(),
            "lockstep: none"
        );
        let (rails, _) = Journal::resume(&fresh, 7, 1_000, 3, true).expect("a new journal");
        assert_eq!(rails, vec![None; 3]);
        std::fs::remove_dir_all(&dir).expect("clean up");
    }
}
