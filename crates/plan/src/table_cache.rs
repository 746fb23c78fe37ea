//! min-energy's energy tables kept on disk between runs.
//!
//! A table takes 1-3 s to fly ([`crate::min_energy::table_for`]) and every `regroup plan
//! --planner min-energy` is a new process, so without a disk cache each one flies it again
//! (1.5 s for a paper case whose plan then takes milliseconds). The tables are kept in one
//! directory ([`set_table_cache_dir`]; the CLI and the Python package use
//! [`default_table_cache_dir`]), one small JSON file each, at most [`KEPT_TABLES`] of them.
//!
//! A table read back is the one flown, to the bit (each f64 is stored as its bits), and it is
//! used only for the very model that flew it: the file holds its key, which names regroup's
//! version, [`TABLE_FORMAT`], every simulation parameter the flights depend on, the grid, the
//! synchronized duration, and the model's *fingerprint*: the bits of E of two moves flown now
//! with those parameters, one of 5 m and one of 30 m (past the tracking error's clamp). A change
//! to the model, the controller's design or the integrator that changes either E changes the
//! key, so such a table is flown again even when the version is the same (a build from a
//! working tree); a change that leaves both E the same to the bit is not seen (say, one that
//! acts only on moves longer than 30 m). Reading or writing the cache never fails a plan: a file that
//! cannot be read, parsed or matched is flown again and replaced, and a directory that cannot
//! be written is left alone.

use std::hash::{Hash, Hasher};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

use regroup_core::Point;
use regroup_sim::SimParams;
use regroup_sim::energy::{EnergyGrid, EnergyTable, fly_displacements};
use serde::{Deserialize, Serialize};

/// The layout of a cached table and the way tables are flown. Bump it with any change to how
/// [`EnergyTable`] flies its moves or measures its error that the model's fingerprint cannot
/// see (the moves flown side by side, the validation moves, where each E is read).
pub const TABLE_FORMAT: u32 = 1;

/// The most tables kept in the directory; the least recently used (written or read) go first. Synchronized
/// tables are flown per common duration, so a sweep would otherwise leave one per case (each
/// file is a few kilobytes).
pub const KEPT_TABLES: usize = 256;

/// The environment variable that sets [`default_table_cache_dir`]: a directory, or `off` (or
/// empty) for no disk cache.
pub const CACHE_DIR_VARIABLE: &str = "REGROUP_CACHE_DIR";

static DIR: RwLock<Option<PathBuf>> = RwLock::new(None);

/// Why the last table could not be kept, until [`take_write_error`] asks.
static WRITE_ERROR: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Why the process could not keep a table it flew in the cache directory (the directory and the
/// system's reason), if it could not since the last call: planning goes on without the cache,
/// so a caller that wants the user told (the CLI warns once a run ends) asks here.
pub fn take_write_error() -> Option<String> {
    WRITE_ERROR.lock().unwrap_or_else(|p| p.into_inner()).take()
}

/// Keeps min-energy's energy tables in `dir` from now on (created when first written), or on
/// no disk at all with `None` (the default of the library: a process-wide setting, which the
/// CLI and the Python package set to [`default_table_cache_dir`]).
pub fn set_table_cache_dir(dir: Option<PathBuf>) {
    *DIR.write().unwrap_or_else(|p| p.into_inner()) = dir;
}

/// The directory tables are kept in, if any ([`set_table_cache_dir`]).
pub fn table_cache_dir() -> Option<PathBuf> {
    DIR.read().unwrap_or_else(|p| p.into_inner()).clone()
}

/// `$REGROUP_CACHE_DIR` if set (`off` or empty: `None`), else `energy-tables` in regroup's
/// folder of the user's cache directory (`~/.cache/regroup` on Linux, `~/Library/Caches/regroup`
/// on macOS), or `None` where the system has none.
pub fn default_table_cache_dir() -> Option<PathBuf> {
    match std::env::var_os(CACHE_DIR_VARIABLE) {
        Some(dir) if dir.is_empty() || dir == "off" => None,
        // Absolute: every command of a script then uses the same folder, wherever it runs.
        Some(dir) => Some(std::path::absolute(&dir).unwrap_or_else(|_| PathBuf::from(dir))),
        None => dirs::cache_dir().map(|d| d.join("regroup").join("energy-tables")),
    }
}

/// One table on disk.
#[derive(Serialize, Deserialize)]
struct Record {
    /// What it was flown for ([`key`]), compared whole on reading.
    key: String,
    /// [`EnergyTable::log_energies`], each as its bits.
    log_energy: Vec<u64>,
    /// [`EnergyTable::relative_error`]'s bits.
    relative_error: u64,
    /// [`EnergyTable::worst_move`]'s coordinates' bits.
    worst_move: [u64; 3],
}

/// Everything the table flown for `step` (the step reference's parameters), `grid` and
/// `duration_s` depends on, with the model's fingerprint; `None` if the fingerprint's move
/// cannot be flown (the table then cannot either).
fn key(step: &SimParams, grid: &EnergyGrid, duration_s: Option<f64>) -> Option<String> {
    // Debug prints each f64 so that it parses back to the same bits: the key names the values
    // exactly. The fields are those the in-process cache compares (`min_energy::cached_table`);
    // the time limit is not among them, since the table's flights raise it to 600 s and more
    // (`flight_params`), past which no move the table holds is still unsettled. The
    // fingerprint's moves: a short one, and one past the tracking error's clamp (12 m by
    // default), where the controller's saturation decides E.
    let fingerprint = fly_displacements(
        step,
        &[Point::new(3.0, 4.0, 0.0), Point::new(0.0, 30.0, 0.0)],
        duration_s,
    )
    .ok()?;
    Some(format!(
        "regroup {} energy table format {TABLE_FORMAT}\nquadcopter {:?}\nweights {:?}\n\
         dt {:?} tracking clamp {:?} settling {:?} m {:?} m/s\ngrid {grid:?}\nduration {:?}\n\
         fingerprint {:016x} {:016x}",
        env!("CARGO_PKG_VERSION"),
        step.quad,
        step.weights,
        step.dt,
        step.max_tracking_error_m,
        step.settle_distance_m,
        step.settle_speed_m_s,
        duration_s,
        fingerprint[0].to_bits(),
        fingerprint[1].to_bits()
    ))
}

/// The file a key's table is kept in (a hash of the key: two keys may share one, and the key
/// inside tells them apart).
fn file_for(dir: &Path, key: &str) -> PathBuf {
    let mut hasher = std::hash::DefaultHasher::new();
    key.hash(&mut hasher);
    dir.join(format!("energy-table-{:016x}.json", hasher.finish()))
}

/// A handle on the cached copy of one table.
pub(crate) struct CachedTable {
    file: PathBuf,
    key: String,
}

impl CachedTable {
    /// The cache entry of the table for `step`, `grid` and `duration_s`, when a cache directory
    /// is set.
    pub(crate) fn find(
        step: &SimParams,
        grid: &EnergyGrid,
        duration_s: Option<f64>,
    ) -> Option<CachedTable> {
        CachedTable::find_in(&table_cache_dir()?, step, grid, duration_s)
    }

    /// The entry in `dir`.
    fn find_in(
        dir: &Path,
        step: &SimParams,
        grid: &EnergyGrid,
        duration_s: Option<f64>,
    ) -> Option<CachedTable> {
        let key = key(step, grid, duration_s)?;
        Some(CachedTable {
            file: file_for(dir, &key),
            key,
        })
    }

    /// The table kept there, if it is the one asked for.
    pub(crate) fn read(
        &self,
        step: &SimParams,
        grid: &EnergyGrid,
        duration_s: Option<f64>,
    ) -> Option<EnergyTable> {
        let text = std::fs::read_to_string(&self.file).ok()?;
        let record: Record = serde_json::from_str(&text).ok()?;
        if record.key != self.key {
            return None;
        }
        // Used now: the eviction goes by the time a table was last used (written or read), so
        // that a sweep of synchronized tables does not push out the step table every plan reads.
        if let Ok(file) = std::fs::File::options().write(true).open(&self.file) {
            let _ = file.set_modified(std::time::SystemTime::now());
        }
        EnergyTable::from_flown(
            step,
            grid.clone(),
            duration_s,
            record.log_energy.into_iter().map(f64::from_bits).collect(),
            f64::from_bits(record.relative_error),
            Point::from(record.worst_move.map(f64::from_bits)),
        )
        .ok()
    }

    /// Keeps `table` there (written whole or not at all: a temporary file renamed into place,
    /// removed if writing fails), then removes the least recently used tables beyond
    /// [`KEPT_TABLES`]. Errors do not stop planning (the cache is
    /// only a shortcut); the last is kept for [`take_write_error`].
    pub(crate) fn write(&self, table: &EnergyTable) {
        let record = Record {
            key: self.key.clone(),
            log_energy: table.log_energies().iter().map(|e| e.to_bits()).collect(),
            relative_error: table.relative_error().to_bits(),
            worst_move: table.worst_move().map(f64::to_bits).into(),
        };
        let Some(dir) = self.file.parent() else {
            return;
        };
        let written = (|| -> std::io::Result<()> {
            std::fs::create_dir_all(dir)?;
            let mut file = tempfile::Builder::new()
                .prefix(PARTIAL_PREFIX)
                .tempfile_in(dir)?;
            file.write_all(serde_json::to_string(&record)?.as_bytes())?;
            file.persist(&self.file)?;
            Ok(())
        })();
        match written {
            Ok(()) => evict(dir),
            Err(error) => {
                *WRITE_ERROR.lock().unwrap_or_else(|p| p.into_inner()) =
                    Some(format!("{}: {error}", dir.display()));
            }
        }
    }
}

/// The start of a table file's name while it is being written.
const PARTIAL_PREFIX: &str = ".energy-table-partial-";

/// Removes the least recently used tables of `dir` beyond [`KEPT_TABLES`] (by modification time,
/// which [`CachedTable::read`] sets).
fn evict(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let an_hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
    let mut tables: Vec<(std::time::SystemTime, PathBuf)> = Vec::new();
    for entry in entries.filter_map(Result::ok) {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let Some(modified) = entry.metadata().and_then(|m| m.modified()).ok() else {
            continue;
        };
        if name.starts_with("energy-table-") && name.ends_with(".json") {
            tables.push((modified, entry.path()));
        } else if name.starts_with(PARTIAL_PREFIX) && modified < an_hour_ago {
            // Left by a process stopped while it wrote (Ctrl-C): no writer takes an hour.
            let _ = std::fs::remove_file(entry.path());
        }
    }
    if tables.len() <= KEPT_TABLES {
        return;
    }
    tables.sort();
    for (_, path) in &tables[..tables.len() - KEPT_TABLES] {
        let _ = std::fs::remove_file(path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small grid, quick to fly: three lengths, two azimuths.
    fn small_grid() -> EnergyGrid {
        EnergyGrid {
            lengths: vec![1.0, 4.0, 9.0],
            azimuths: vec![0.0, std::f64::consts::FRAC_PI_4],
            elevations: vec![0.0],
        }
    }

    fn step() -> SimParams {
        SimParams::default()
    }

    /// Every f64 the table holds, as bits (PartialEq alone would take -0.0 for 0.0).
    fn bits(t: &EnergyTable) -> (Vec<u64>, u64, [u64; 3]) {
        (
            t.log_energies().iter().map(|e| e.to_bits()).collect(),
            t.relative_error().to_bits(),
            t.worst_move().map(f64::to_bits).into(),
        )
    }

    #[test]
    fn a_table_read_back_is_the_one_flown_to_the_bit_under_either_reference() {
        let dir = tempfile::tempdir().unwrap();
        for duration in [None, Some(12.5)] {
            let flown = match duration {
                None => EnergyTable::fly(&step(), small_grid()),
                Some(d) => EnergyTable::fly_synchronized(&step(), small_grid(), d),
            }
            .unwrap();
            let entry = CachedTable::find_in(dir.path(), &step(), &small_grid(), duration).unwrap();
            assert!(
                entry.read(&step(), &small_grid(), duration).is_none(),
                "empty"
            );
            entry.write(&flown);
            let read = entry.read(&step(), &small_grid(), duration).unwrap();
            assert_eq!(read, flown);
            assert_eq!(bits(&read), bits(&flown));
        }
        // One file each: the two references' keys differ.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_table_of_another_model_or_grid_or_a_damaged_file_is_not_used() {
        let dir = tempfile::tempdir().unwrap();
        let flown = EnergyTable::fly(&step(), small_grid()).unwrap();
        let entry = CachedTable::find_in(dir.path(), &step(), &small_grid(), None).unwrap();
        entry.write(&flown);
        // Another model: 1 % heavier. Its fingerprint (and parameters) differ, so its key does;
        // even given this very file it is refused.
        let mut heavier = step();
        heavier.quad.mass *= 1.01;
        let other = CachedTable::find_in(dir.path(), &heavier, &small_grid(), None).unwrap();
        assert_ne!(other.key, entry.key);
        assert_ne!(other.file, entry.file);
        std::fs::copy(&entry.file, &other.file).unwrap();
        assert!(other.read(&heavier, &small_grid(), None).is_none());
        // A key that differs in one character only, the fingerprint's last digit (as a model
        // changed in the code but not in its parameters would give): not used.
        let text = std::fs::read_to_string(&entry.file).unwrap();
        let at = text.find("fingerprint ").unwrap() + "fingerprint ".len() + 15;
        let flipped = if &text[at..=at] == "0" { "1" } else { "0" };
        let stale = format!("{}{flipped}{}", &text[..at], &text[at + 1..]);
        std::fs::write(&entry.file, stale).unwrap();
        assert!(entry.read(&step(), &small_grid(), None).is_none());
        // Another grid.
        let mut wider = small_grid();
        wider.lengths.push(16.0);
        let grid_entry = CachedTable::find_in(dir.path(), &step(), &wider, None).unwrap();
        assert_ne!(grid_entry.key, entry.key);
        // A cut-off file, and one whose values do not fit the grid.
        entry.write(&flown);
        let text = std::fs::read_to_string(&entry.file).unwrap();
        std::fs::write(&entry.file, &text[..text.len() / 2]).unwrap();
        assert!(entry.read(&step(), &small_grid(), None).is_none());
        let mut record: Record = serde_json::from_str(&text).unwrap();
        record.log_energy.pop();
        std::fs::write(&entry.file, serde_json::to_string(&record).unwrap()).unwrap();
        assert!(entry.read(&step(), &small_grid(), None).is_none());
        // Written again, it is read again.
        entry.write(&flown);
        assert_eq!(entry.read(&step(), &small_grid(), None).unwrap(), flown);
    }

    #[test]
    fn the_directory_keeps_the_most_recently_used_tables_only() {
        let dir = tempfile::tempdir().unwrap();
        let old = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
        let set_modified = |path: &Path, at: std::time::SystemTime| {
            std::fs::File::options()
                .write(true)
                .open(path)
                .unwrap()
                .set_modified(at)
                .unwrap();
        };
        // A table written long ago but read just now: used, so kept.
        let flown = EnergyTable::fly(&step(), small_grid()).unwrap();
        let read = CachedTable::find_in(dir.path(), &step(), &small_grid(), None).unwrap();
        read.write(&flown);
        set_modified(&read.file, old - std::time::Duration::from_secs(60));
        assert!(read.read(&step(), &small_grid(), None).is_some());
        for k in 0..KEPT_TABLES + 2 {
            let path = dir.path().join(format!("energy-table-{k:016x}.json"));
            std::fs::write(&path, "{}").unwrap();
            set_modified(&path, old + std::time::Duration::from_secs(k as u64));
        }
        // Not a table: never removed.
        std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
        // Files left half-written: removed once an hour old.
        let stale = dir.path().join(format!("{PARTIAL_PREFIX}stale"));
        std::fs::write(&stale, "{").unwrap();
        set_modified(&stale, old);
        std::fs::write(dir.path().join(format!("{PARTIAL_PREFIX}fresh")), "{").unwrap();
        let mut wider = small_grid();
        wider.lengths.push(16.0);
        let table = EnergyTable::fly(&step(), wider.clone()).unwrap();
        let newest = CachedTable::find_in(dir.path(), &step(), &wider, None).unwrap();
        newest.write(&table);
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names.len(),
            KEPT_TABLES + 2,
            "the tables kept, notes.txt and the fresh partial file: {names:?}"
        );
        assert!(names.contains(&"notes.txt".to_owned()));
        assert!(names.contains(&format!("{PARTIAL_PREFIX}fresh")));
        assert!(!stale.exists());
        assert!(newest.file.exists() && read.file.exists(), "used last");
        // KEPT_TABLES + 4 tables: the four least recently used went.
        for k in 0..4 {
            let name = format!("energy-table-{k:016x}.json");
            assert!(!names.contains(&name), "{name}");
        }
        assert!(names.contains(&format!("energy-table-{:016x}.json", 4)));
    }
}
