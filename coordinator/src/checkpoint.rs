//! Checkpoints: everything needed to continue a run bit for bit (the resolved spec, how the
//! slaves were launched, the master's surface state, both slaves' state blobs, the samples
//! recorded so far), encoded with serde + bincode 2.
//!
//! File layout: a 24-byte header — the magic `FLXSWCP\n`, the format version (u32 LE), the
//! payload length (u64 LE) and the CRC-32 of the payload (u32 LE) — then the payload. The
//! header makes a torn write (short file), a flipped byte (CRC) or a foreign file (magic)
//! a clear error before anything is decoded.
//!
//! A run keeps its last two checkpoints in its work directory: `checkpoint.bin` (newest) and
//! `checkpoint.prev.bin`. [`save_rotating`] moves the newest to the previous slot and writes
//! the new one atomically (`shared::files::write_atomic`: temp file, fsync, rename, directory
//! fsync); if that fails (disk full), the previous one is moved back, so the last good
//! checkpoint stays where it was. [`read_latest`] takes the newest that reads back intact and
//! says why it passed over a newer one.

use crate::launch::LaunchPlan;
use crate::master::{MasterState, Timing};
use crate::record::outdir::OutputDir;
use crate::record::Recorder;
use crate::settings::CoordinatorSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format version of the checkpoint file; bumped when [`Checkpoint`] changes.
pub const CHECKPOINT_FORMAT: u32 = 4;

/// The first bytes of every checkpoint file.
pub const MAGIC: [u8; 8] = *b"FLXSWCP\n";

/// Bytes before the payload: magic, format, payload length, CRC-32.
pub const HEADER_BYTES: usize = 8 + 4 + 8 + 4;

/// One checkpoint. Built with [`Checkpoint::new`], which stamps [`CHECKPOINT_FORMAT`]; the
/// field order below is the payload layout (bincode writes fields in declaration order).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`CHECKPOINT_FORMAT`] of the writer; private, so only [`Checkpoint::new`] sets it.
    format: u32,
    /// The resolved spec as TOML.
    pub spec_toml: String,
    /// The `[coordinator]` section.
    pub settings: CoordinatorSpec,
    /// How the slaves were launched.
    pub launch: LaunchPlan,
    /// Master and slave states.
    pub master: MasterState,
    /// Samples so far.
    pub recorder: Recorder,
    /// Time spent so far.
    pub timing: Timing,
}

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a checkpoint of this format, or it is damaged.
    #[error("{path}: not a readable checkpoint: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Neither of a run's two checkpoints can be used.
    #[error("{dir}: no usable checkpoint: {newest}; {previous}")]
    NoneUsable {
        /// The work directory.
        dir: PathBuf,
        /// Why the newest was refused.
        newest: String,
        /// Why the previous one was refused.
        previous: String,
    },
}

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// Decodes a payload with bincode's byte limit set to a few times the payload's length
/// (bincode allocates a container as long as its length prefix claims, before reading it;
/// a damaged or forged prefix could otherwise ask for exabytes). In-memory sizes exceed the
/// encoded ones by at most 4× (a varint-coded u32 of one byte held in four), so 8× the
/// payload, rounded up to the next power of four, never refuses an intact file. The limit is
/// a const generic, hence the tiers.
fn decode_bounded(payload: &[u8]) -> Result<(Checkpoint, usize), bincode::error::DecodeError> {
    let need = (payload.len() as u64).saturating_mul(8);
    macro_rules! tiers {
        ($($bits:literal)*) => {
            $(
                if need <= 1u64 << $bits {
                    return bincode::serde::borrow_decode_from_slice(
                        payload,
                        config().with_limit::<{ 1usize << $bits }>(),
                    );
                }
            )*
        };
    }
    tiers!(16 18 20 22 24 26 28 30 32 34 36 38 40 42);
    bincode::serde::borrow_decode_from_slice(payload, config().with_limit::<{ 1usize << 46 }>())
}

impl Checkpoint {
    /// A checkpoint of the current format ([`CHECKPOINT_FORMAT`]).
    pub fn new(
        spec_toml: String,
        settings: CoordinatorSpec,
        launch: LaunchPlan,
        master: MasterState,
        recorder: Recorder,
        timing: Timing,
    ) -> Checkpoint {
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            spec_toml,
            settings,
            launch,
            master,
            recorder,
            timing,
        }
    }

    /// The format version this checkpoint was written with.
    pub fn format(&self) -> u32 {
        self.format
    }

    /// The file's bytes: header and payload.
    pub fn encode(&self, path: &Path) -> Result<Vec<u8>, CheckpointError> {
        // The payload is encoded after room for the header, which is filled in afterwards:
        // one buffer, not a second copy of a state that may be gigabytes.
        let mut bytes = vec![0u8; HEADER_BYTES];
        bincode::serde::encode_into_std_write(self, &mut bytes, config()).map_err(|e| {
            CheckpointError::Format {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        })?;
        let len = (bytes.len() - HEADER_BYTES) as u64;
        let crc = crc32fast::hash(&bytes[HEADER_BYTES..]);
        bytes[..8].copy_from_slice(&MAGIC);
        bytes[8..12].copy_from_slice(&self.format.to_le_bytes());
        bytes[12..20].copy_from_slice(&len.to_le_bytes());
        bytes[20..24].copy_from_slice(&crc.to_le_bytes());
        Ok(bytes)
    }

    /// Reads a checkpoint from the bytes of file `path` (named in errors). Never panics:
    /// any damage is a [`CheckpointError::Format`].
    pub fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint, CheckpointError> {
        let format = |message: String| CheckpointError::Format {
            path: path.to_path_buf(),
            message,
        };
        if bytes.len() < HEADER_BYTES || bytes[..8] != MAGIC {
            return Err(format(
                "no checkpoint header (a file of another kind, or cut short)".into(),
            ));
        }
        let word = |at: usize| {
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let version = word(8);
        if version != CHECKPOINT_FORMAT {
            return Err(format(format!(
                "format {version} but this coordinator reads {CHECKPOINT_FORMAT}"
            )));
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&bytes[12..20]);
        let len = u64::from_le_bytes(len);
        let payload = &bytes[HEADER_BYTES..];
        if payload.len() as u64 != len {
            return Err(format(format!(
                "the header announces {len} payload bytes, the file holds {} (torn write?)",
                payload.len()
            )));
        }
        let (crc, expected) = (crc32fast::hash(payload), word(20));
        if crc != expected {
            return Err(format(format!(
                "checksum mismatch (CRC-32 {crc:08x}, header {expected:08x}): the file is damaged"
            )));
        }
        let (cp, used) = decode_bounded(payload).map_err(|e| format(e.to_string()))?;
        if used != payload.len() {
            return Err(format(format!("{} trailing bytes", payload.len() - used)));
        }
        if cp.format != CHECKPOINT_FORMAT {
            return Err(format(format!(
                "payload format {} but the header says {CHECKPOINT_FORMAT}",
                cp.format
            )));
        }
        Ok(cp)
    }

    /// Writes `self` to `path` atomically (temp file, fsync, rename).
    pub fn write_atomic(&self, path: &Path) -> Result<(), CheckpointError> {
        let bytes = self.encode(path)?;
        shared::files::write_atomic(path, &bytes).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a checkpoint written by [`Checkpoint::write_atomic`].
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Checkpoint::decode(&bytes, path)
    }
}

/// Writes `cp` as the newest checkpoint of `out`, keeping the one it replaces as the
/// previous (see the module doc). Returns the path written.
pub fn save_rotating(cp: &Checkpoint, out: &OutputDir) -> Result<PathBuf, CheckpointError> {
    let (newest, previous) = (out.checkpoint(), out.previous_checkpoint());
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CheckpointError::Io { path, source }
    };
    let bytes = cp.encode(&newest)?;
    let rotated = newest.exists();
    if rotated {
        std::fs::rename(&newest, &previous).map_err(io(&newest))?;
    }
    if let Err(source) = shared::files::write_atomic(&newest, &bytes) {
        // Put the last good checkpoint back where `resume` looks first.
        if rotated {
            let _ = std::fs::rename(&previous, &newest);
        }
        return Err(CheckpointError::Io {
            path: newest,
            source,
        });
    }
    Ok(newest)
}

/// The newest intact checkpoint of `out`, its path, and a warning for each newer one that was
/// passed over. A damaged newest checkpoint is moved aside to `checkpoint.bin.corrupt` (kept
/// for inspection, out of the rotation, so the next save cannot push the good one out).
/// Neither usable: [`CheckpointError::NoneUsable`] (or the plain I/O error when the run has
/// no checkpoint at all).
pub fn read_latest(out: &OutputDir) -> Result<(Checkpoint, PathBuf, Vec<String>), CheckpointError> {
    let (newest, previous) = (out.checkpoint(), out.previous_checkpoint());
    let first = match Checkpoint::read(&newest) {
        Ok(cp) => return Ok((cp, newest, Vec::new())),
        Err(e) => e,
    };
    let newest_missing = matches!(&first, CheckpointError::Io { source, .. }
        if source.kind() == std::io::ErrorKind::NotFound);
    match Checkpoint::read(&previous) {
        Ok(cp) => {
            let mut warnings = vec![format!(
                "{first}; continuing from the previous checkpoint {} (step {})",
                previous.display(),
                cp.master.step
            )];
            if !newest_missing {
                let aside = out.work.join(format!(
                    "{}.corrupt",
                    crate::record::outdir::CHECKPOINT_FILE
                ));
                match std::fs::rename(&newest, &aside) {
                    Ok(()) => {
                        warnings.push(format!("moved the damaged file to {}", aside.display()))
                    }
                    Err(e) => warnings.push(format!("could not move it aside: {e}")),
                }
            }
            Ok((cp, previous, warnings))
        }
        Err(CheckpointError::Io { source, .. })
            if newest_missing && source.kind() == std::io::ErrorKind::NotFound =>
        {
            Err(first)
        }
        Err(second) => Err(CheckpointError::NoneUsable {
            dir: out.work.clone(),
            newest: first.to_string(),
            previous: second.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::launch::Slaves;
    use shared::slave::SurfaceMesh;

    fn sample() -> Checkpoint {
        let mesh = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: (0..18).map(|i| i as f64 * 0.1).collect(),
        };
        Checkpoint::new(
            "[run]\nperiods = 1.0\n".into(),
            CoordinatorSpec::default(),
            LaunchPlan {
                slaves: Slaves::InProcessTestDoubles,
                timeout_s: 3.0,
                checkpoint_every: Some(0.5),
            },
            MasterState {
                step: 7,
                surface: mesh.initial.clone(),
                fluid: vec![1, 2, 3],
                solid: vec![],
                frame: crate::master::GridFrame {
                    velocity: [-0.01, 0.0, 0.0],
                    displacement: [-3.5, 0.0, 0.0],
                },
                previous_forces: vec![0.25; 9],
            },
            Recorder::new(&mesh, 40.0, 5),
            Timing::default(),
        )
    }

    /// Where the committed bytes of [`golden`] for the current format live.
    fn golden_path() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("tests/data/checkpoint-v{CHECKPOINT_FORMAT}.bin"))
    }

    /// A fixed checkpoint with every field set here (no defaults that may drift), every
    /// container non-empty and the richest launch variant, so the bytes cover the whole layout.
    fn golden() -> Checkpoint {
        use crate::master::GridFrame;
        use crate::supervise::SlaveCommand;
        use crate::swimmer::Row;
        let mesh = SurfaceMesh {
            triangles: vec![[0, 1, 2]],
            initial: (0..18).map(|i| i as f64 * 0.25).collect(),
        };
        let mut recorder = Recorder::new(&mesh, 40.0, 5);
        recorder.rows.push(Row {
            step: 1,
            values: std::array::from_fn(|i| i as f64 * 0.5),
        });
        let command = |program: &str| SlaveCommand {
            program: program.into(),
            args: vec!["slave".into(), "--quiet".into()],
        };
        Checkpoint::new(
            "[run]\nperiods = 2.0\n".into(),
            CoordinatorSpec {
                follow_swimmer: Some(true),
                recentre_periods: 3.0,
                steady_periods: Some(4),
                plate_position: Some([1.0, 2.0, 3.0]),
                force_average: true,
            },
            LaunchPlan {
                slaves: Slaves::Processes {
                    fluid: command("fluid"),
                    solid: command("solid"),
                },
                timeout_s: 30.0,
                checkpoint_every: Some(0.5),
            },
            MasterState {
                step: 7,
                surface: mesh.initial.clone(),
                fluid: vec![1, 2, 3],
                solid: vec![4, 5],
                frame: GridFrame {
                    velocity: [-0.01, 0.0, 0.0],
                    displacement: [-3.5, 0.0, 0.0],
                },
                previous_forces: vec![0.25; 9],
            },
            recorder,
            Timing {
                fluid_s: 1.5,
                solid_s: 0.5,
                transport_s: 0.25,
                steps: 7,
                fluid_node_updates: 1e6,
                wall_s: 2.5,
            },
        )
    }

    /// The on-disk layout is pinned: the encoding of [`golden`] equals the bytes committed for
    /// this [`CHECKPOINT_FORMAT`]. A change to any type a checkpoint holds (fields, their
    /// order or types, enum variants) fails here until the format is bumped, so an old
    /// checkpoint is refused by its version instead of misread. `FLEXSWIM_REGENERATE_CHECKPOINT=1`
    /// writes the file of a new format; it never overwrites the file of an existing one.
    #[test]
    fn layout_matches_the_golden_bytes_of_this_format() {
        const REGENERATE: &str = "FLEXSWIM_REGENERATE_CHECKPOINT";
        let path = golden_path();
        let bytes = golden().encode(&path).unwrap();
        let how = format!(
            "bump CHECKPOINT_FORMAT in coordinator/src/checkpoint.rs and regenerate the golden \
             file with `{REGENERATE}=1 cargo test -p coordinator --release golden` (then commit \
             {}; the file of the old format may be deleted)",
            path.display()
        );
        if std::env::var_os(REGENERATE).is_some() && !path.exists() {
            std::fs::write(&path, &bytes).unwrap();
        }
        let committed = std::fs::read(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e}: no golden checkpoint for format {CHECKPOINT_FORMAT}: {how}",
                path.display()
            )
        });
        if committed != bytes {
            let at = committed
                .iter()
                .zip(&bytes)
                .take_while(|(a, b)| a == b)
                .count();
            panic!(
                "the checkpoint layout changed but CHECKPOINT_FORMAT is still {CHECKPOINT_FORMAT} \
                 (encoded {} bytes, committed {}, first difference at byte {at}): {how}",
                bytes.len(),
                committed.len()
            );
        }
        // The committed bytes read back as the same checkpoint.
        let back = Checkpoint::decode(&committed, &path).unwrap();
        let cp = golden();
        assert_eq!(back.format(), CHECKPOINT_FORMAT);
        assert_eq!(
            (
                &back.launch,
                &back.settings,
                &back.recorder,
                &back.master.frame
            ),
            (&cp.launch, &cp.settings, &cp.recorder, &cp.master.frame)
        );
        assert_eq!(back.timing, cp.timing);
    }

    #[test]
    fn round_trip_and_refusals() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cp.bin");
        let cp = sample();
        cp.write_atomic(&path).unwrap();
        assert!(!dir.path().join("cp.bin.tmp").exists());
        let back = Checkpoint::read(&path).unwrap();
        assert_eq!(back.master.step, 7);
        assert_eq!(back.master.fluid, vec![1, 2, 3]);
        assert_eq!(back.master.frame, cp.master.frame);
        assert_eq!(back.settings, cp.settings);
        assert_eq!(back.recorder, cp.recorder);
        assert_eq!(back.launch, cp.launch);

        let good = std::fs::read(&path).unwrap();
        let refused = |bytes: &[u8], needle: &str| {
            let err = Checkpoint::decode(bytes, &path).unwrap_err().to_string();
            assert!(err.contains(needle) && err.contains("cp.bin"), "{err}");
        };
        let mut longer = good.clone();
        longer.push(0);
        refused(&longer, "torn write");
        refused(&good[..good.len() - 1], "torn write");
        refused(&good[..10], "no checkpoint header");
        let mut flipped = good.clone();
        flipped[HEADER_BYTES + 5] ^= 0x10;
        refused(&flipped, "checksum mismatch");
        let mut other = good.clone();
        other[8] = 3;
        refused(&other, "format 3");
        refused(b"not a checkpoint", "no checkpoint header");
        let missing = dir.path().join("missing.bin");
        let err = Checkpoint::read(&missing).unwrap_err().to_string();
        assert!(err.contains("missing.bin"), "{err}");
    }

    /// Two are kept; a damaged newest one is passed over (with a warning, and moved aside),
    /// both damaged is one error naming both; a failed write keeps the last good one.
    #[test]
    fn rotation_and_fallback() {
        let dir = tempfile::tempdir().unwrap();
        let out = OutputDir::new(&dir.path().join("run"));
        out.ensure_work().unwrap();
        let mut cp = sample();
        for step in [10, 20, 30] {
            cp.master.step = step;
            save_rotating(&cp, &out).unwrap();
        }
        let step_of = |p: &Path| Checkpoint::read(p).unwrap().master.step;
        assert_eq!(step_of(&out.checkpoint()), 30);
        assert_eq!(step_of(&out.previous_checkpoint()), 20);
        let (latest, path, warnings) = read_latest(&out).unwrap();
        assert_eq!(
            (latest.master.step, path, warnings.len()),
            (30, out.checkpoint(), 0)
        );

        // Damage the newest: the previous one is used, with a warning naming the damage.
        let mut bytes = std::fs::read(out.checkpoint()).unwrap();
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        std::fs::write(out.checkpoint(), &bytes).unwrap();
        let (latest, path, warnings) = read_latest(&out).unwrap();
        assert_eq!(
            (latest.master.step, &path),
            (20, &out.previous_checkpoint())
        );
        assert!(warnings[0].contains("checksum mismatch"), "{warnings:?}");
        assert!(
            !out.checkpoint().exists(),
            "the damaged file is moved aside"
        );
        // The next save cannot push the good one out: it becomes the previous.
        cp.master.step = 40;
        save_rotating(&cp, &out).unwrap();
        assert_eq!(step_of(&out.previous_checkpoint()), 20);

        // Both damaged: one error, naming both files.
        for p in [out.checkpoint(), out.previous_checkpoint()] {
            std::fs::write(&p, b"FLXSWCP\ngarbage").unwrap();
        }
        let err = read_latest(&out).unwrap_err();
        assert!(matches!(err, CheckpointError::NoneUsable { .. }), "{err}");
        let text = err.to_string();
        assert!(
            text.contains("checkpoint.bin") && text.contains("checkpoint.prev.bin"),
            "{text}"
        );

        // A write that fails (here: the temporary name is taken by a directory) leaves the
        // last good checkpoint in place.
        save_rotating(&cp, &out).unwrap();
        std::fs::create_dir(shared::files::temporary_path(&out.checkpoint())).unwrap();
        cp.master.step = 50;
        let err = save_rotating(&cp, &out).unwrap_err().to_string();
        assert!(err.contains("checkpoint.bin"), "{err}");
        assert_eq!(step_of(&out.checkpoint()), 40);

        // No checkpoint at all: the plain "No such file" error.
        let empty = OutputDir::new(&dir.path().join("none"));
        let err = read_latest(&empty).unwrap_err().to_string();
        assert!(err.contains("checkpoint.bin"), "{err}");
    }

    mod hostile {
        //! Damaged and foreign checkpoint files, systematically: cut short, bytes flipped,
        //! garbage appended, another file entirely, or a well-formed header around a random
        //! payload. Decoding never panics (nor allocates what the file merely claims), and a
        //! damaged file is always refused by name. 10⁵ cases each with a fixed seed;
        //! `FLEXSWIM_FUZZ_CASES=N` runs more.

        use super::*;
        use proptest::prelude::*;
        use proptest::test_runner::{Config, RngSeed};

        fn config() -> Config {
            let cases = shared::fuzz_cases();
            Config {
                cases,
                rng_seed: RngSeed::Fixed(0x6370_6368),
                failure_persistence: None,
                ..Config::default()
            }
        }

        fn good() -> Vec<u8> {
            sample().encode(Path::new("cp.bin")).unwrap()
        }

        #[derive(Debug, Clone)]
        enum Damage {
            Cut(prop::sample::Index),
            Flip(Vec<(prop::sample::Index, u8)>),
            Append(Vec<u8>),
            Foreign(Vec<u8>),
        }

        fn damage() -> impl Strategy<Value = Damage> {
            prop_oneof![
                any::<prop::sample::Index>().prop_map(Damage::Cut),
                proptest::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..6)
                    .prop_map(Damage::Flip),
                proptest::collection::vec(any::<u8>(), 1..32).prop_map(Damage::Append),
                proptest::collection::vec(any::<u8>(), 0..256).prop_map(Damage::Foreign),
            ]
        }

        proptest! {
            #![proptest_config(config())]

            #[test]
            fn damaged_files_are_refused_by_name(d in damage()) {
                let mut bytes = good();
                match &d {
                    Damage::Cut(i) => bytes.truncate(i.index(bytes.len())),
                    Damage::Flip(flips) => {
                        // Distinct positions, so no flip undoes another.
                        let mut seen = std::collections::BTreeSet::new();
                        for (i, x) in flips {
                            let at = i.index(bytes.len());
                            if seen.insert(at) {
                                bytes[at] ^= x;
                            }
                        }
                    }
                    Damage::Append(extra) => bytes.extend_from_slice(extra),
                    Damage::Foreign(other) => bytes.clone_from(other),
                }
                let err = Checkpoint::decode(&bytes, Path::new("dir/cp.bin"));
                prop_assert!(err.is_err(), "{d:?} was accepted");
                let text = err.unwrap_err().to_string();
                prop_assert!(text.starts_with("dir/cp.bin: not a readable checkpoint"), "{text}");
            }

            /// A valid header (right length and checksum) around random bytes exercises the
            /// decoder itself: an error, never a panic or a huge allocation.
            #[test]
            fn random_payloads_behind_a_valid_header_never_panic(
                payload in proptest::collection::vec(any::<u8>(), 0..512)
            ) {
                let mut bytes = Vec::new();
                bytes.extend_from_slice(&MAGIC);
                bytes.extend_from_slice(&CHECKPOINT_FORMAT.to_le_bytes());
                bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
                bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
                bytes.extend_from_slice(&payload);
                let _ = Checkpoint::decode(&bytes, Path::new("cp.bin"));
            }
        }
    }
}
