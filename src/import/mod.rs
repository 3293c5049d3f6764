//! Readers for the files labs actually record (Tracker, phyphox, Vernier,
//! PASCO, Arduino serial logs, any CSV with a column map), converted into a
//! dataset run (`runs/<name>.csv` in springid's format).
//!
//! Every reader ends in the same place: series in SI keyed by springid
//! column ([`Imported`]), with what was mapped, what was converted, which
//! lines were dropped and why. [`import_into`] then writes the run (never
//! replacing a different one without `force`) and loads the dataset back,
//! so what was written is what `springid check` accepts.

mod arduino;
mod columns;
mod csvmap;
mod extract;
mod notice;
mod phyphox;
pub mod table;
mod timebase;
mod tracker;
mod trk;
pub mod units;
mod vendor;

use crate::data::{DataError, DatasetErrors};
use crate::io::{sha256_hex, write_output, OutputError, WriteOutcome};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
pub use table::Separator;
pub use units::{Dimension, Target, Unit};

/// The lab software a file comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Open Source Physics Tracker data export (tab or comma, optional track-name line, t x y).
    Tracker,
    /// phyphox CSV export (six separator/decimal variants) or its zip with meta/.
    Phyphox,
    /// Vernier Logger Pro / Graphical Analysis CSV ("Run 1: Time (s)", "Latest: ...").
    Vernier,
    /// PASCO Capstone / SPARKvue CSV ("Time (s) Run #1").
    Pasco,
    /// Arduino serial log (millis, raw counts, corrupt first lines).
    Arduino,
    /// Any delimited file with a column map (--map t=Time,angle=Angle).
    Csv,
}

impl Format {
    /// Every reader.
    pub const ALL: [Format; 6] = [
        Format::Tracker,
        Format::Phyphox,
        Format::Vernier,
        Format::Pasco,
        Format::Arduino,
        Format::Csv,
    ];

    /// Name as on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Format::Tracker => "tracker",
            Format::Phyphox => "phyphox",
            Format::Vernier => "vernier",
            Format::Pasco => "pasco",
            Format::Arduino => "arduino",
            Format::Csv => "csv",
        }
    }
}

// Serialised as its command-line name (the schema a plain string, as when it was one).
crate::words::word_enum!(Format, "import format");

/// Axis of a three-axis gyroscope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Axis {
    /// x
    X,
    /// y
    Y,
    /// z
    Z,
}

impl Axis {
    /// "x", "y" or "z".
    pub fn as_str(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// One `--map target=source[:unit]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct MapEntry {
    /// springid column to fill.
    pub target: Target,
    /// Header name (exact, or without its unit, case-insensitive) or 1-based column number.
    pub source: String,
    /// Unit when the header has none (or to override it).
    pub unit: Option<Unit>,
}

impl MapEntry {
    /// Parse `target=source` or `target=source:unit`.
    pub fn parse(s: &str) -> Result<MapEntry, String> {
        let (target, source) = s
            .split_once('=')
            .ok_or_else(|| format!("'{s}' is not target=source (e.g. t=Time or angle=3:deg)"))?;
        let target = Target::parse(target).ok_or_else(|| {
            format!(
                "'{}' is not a springid column; use one of {}",
                target.trim(),
                Target::NAMES
            )
        })?;
        let (source, unit) = match source.rsplit_once(':') {
            Some((src, u)) if units::parse_unit(u).is_some() => {
                (src.trim().to_string(), units::parse_unit(u))
            }
            _ => (source.trim().to_string(), None),
        };
        if source.is_empty() {
            return Err(format!("'{s}': the source column is empty"));
        }
        Ok(MapEntry {
            target,
            source,
            unit,
        })
    }
}

/// A linear calibration of raw counts: value = gain * counts + offset, in `unit`.
#[derive(Debug, Clone, PartialEq)]
pub struct CountsCalibration {
    /// Column it applies to.
    pub target: Target,
    /// Per count [unit].
    pub gain: f64,
    /// [unit].
    pub offset: f64,
    /// Unit of the calibrated value (deg, rad, mm, m, ...).
    pub unit: Unit,
}

impl CountsCalibration {
    /// Parse `angle=gain,offset,unit` (e.g. `angle=0.3516,-180,deg`).
    pub fn parse(s: &str) -> Result<CountsCalibration, String> {
        let (target, rest) = s
            .split_once('=')
            .ok_or_else(|| format!("'{s}' is not target=gain,offset,unit"))?;
        let target = Target::parse(target)
            .ok_or_else(|| format!("'{target}' is not a springid column ({})", Target::NAMES))?;
        let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
        let [g, o, u] = parts[..] else {
            return Err(format!(
                "'{s}': give gain,offset,unit (value = gain x counts + offset)"
            ));
        };
        let gain: f64 = g.parse().map_err(|_| format!("'{g}' is not a number"))?;
        let offset: f64 = o.parse().map_err(|_| format!("'{o}' is not a number"))?;
        if !gain.is_finite() || gain == 0.0 || !offset.is_finite() {
            return Err(format!(
                "'{s}': gain must be finite and non-zero, offset finite"
            ));
        }
        let unit = units::parse_unit(u).ok_or_else(|| format!("'{u}' is not a unit"))?;
        if unit.dimension != target.dimension() {
            return Err(format!(
                "'{s}': {} is {}, but {} needs {}",
                unit.name,
                unit.dimension.as_str(),
                target.column(),
                target.dimension().as_str()
            ));
        }
        Ok(CountsCalibration {
            target,
            gain,
            offset,
            unit,
        })
    }
}

/// An analog-to-digital converter: counts to volts as counts x vref / (2^bits - 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adc {
    /// Resolution [bits].
    pub bits: u32,
    /// Reference voltage [V].
    pub vref: f64,
}

impl Adc {
    /// Parse `bits,vref` (e.g. `10,5.0`).
    pub fn parse(s: &str) -> Result<Adc, String> {
        let (b, v) = s
            .split_once(',')
            .ok_or_else(|| format!("'{s}' is not bits,vref (e.g. 10,5.0)"))?;
        let bits: u32 = b
            .trim()
            .parse()
            .ok()
            .filter(|b| (1..=32).contains(b))
            .ok_or_else(|| format!("'{b}' is not a resolution of 1 to 32 bits"))?;
        let vref: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v > 0.0)
            .ok_or_else(|| format!("'{v}' is not a positive reference voltage"))?;
        Ok(Adc { bits, vref })
    }

    /// Volts per count.
    pub fn volts_per_count(&self) -> f64 {
        self.vref / ((1u64 << self.bits) - 1) as f64
    }
}

/// Everything a reader may be told.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Tracker: the pivot in the export's frame and units (when the origin is not the pivot).
    pub pivot: Option<(f64, f64)>,
    /// Tracker: the length unit of the export (Tracker writes the calibration's units).
    pub length_unit: Option<Unit>,
    /// Tracker: the video's frame rate [frames/s], to rebuild rounded times exactly.
    pub frame_rate: Option<f64>,
    /// Tracker: the y axis of the export points down.
    pub flip_y: bool,
    /// Tracker: the track to take from a multi-track export.
    pub track: Option<String>,
    /// phyphox: the gyroscope axis the pendulum swings about (default: the one that moves most).
    pub axis: Option<Axis>,
    /// phyphox zip: the export set (CSV file) to read.
    pub table: Option<String>,
    /// Vernier/PASCO: the run to take ("Run 2", "Latest", or its number).
    pub source_run: Option<String>,
    /// Explicit column map (csv, arduino; overrides the others' automatic mapping).
    pub map: Vec<MapEntry>,
    /// Multiply a column (after conversion to SI) by a factor.
    pub scale: Vec<(Target, f64)>,
    /// Add to a column (after conversion to SI and scaling) [SI].
    pub offset: Vec<(Target, f64)>,
    /// Arduino: calibrations of raw counts.
    pub calibration: Vec<CountsCalibration>,
    /// Arduino: counts to volts for `stretch_V`/`angle_V` columns.
    pub adc: Option<Adc>,
    /// Separator, when detection should be overridden.
    pub separator: Option<Separator>,
    /// Decimal mark, when detection should be overridden.
    pub decimal: Option<char>,
}

impl Options {
    fn scale_of(&self, t: Target) -> f64 {
        self.scale
            .iter()
            .filter(|(x, _)| *x == t)
            .map(|(_, s)| *s)
            .product()
    }
    fn offset_of(&self, t: Target) -> f64 {
        self.offset
            .iter()
            .filter(|(x, _)| *x == t)
            .map(|(_, s)| *s)
            .sum()
    }
    /// The options as words, for the run file's fingerprint.
    fn fingerprint_words(&self) -> String {
        format!("{self:?}")
    }
}

/// A file read into springid's columns (SI), before it is written.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// The other columns by target.
    pub channels: BTreeMap<Target, Vec<f64>>,
    /// Source line of each sample.
    pub lines: Vec<usize>,
    /// springid column -> where it came from and how it was converted.
    pub columns: BTreeMap<String, String>,
    /// Source lines not used, each with the reason.
    pub skipped: Vec<String>,
    /// What the reader noticed and did.
    pub notes: Vec<String>,
}

/// What `springid import` did.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ImportReport {
    /// Reader used (`tracker`, `phyphox`, `vernier`, `pasco`, `arduino`, `csv`).
    pub format: Format,
    /// The file read.
    pub source: String,
    /// SHA-256 of the file read.
    pub source_sha256: String,
    /// Dataset folder written into.
    pub dataset: String,
    /// Run name.
    pub run: String,
    /// Columns written, each with the source column it came from and the
    /// conversion applied (e.g. "Angle (deg) x pi/180").
    pub columns: BTreeMap<String, String>,
    /// Rows written.
    pub samples: usize,
    /// Rows of the source skipped, each with line and reason.
    pub skipped: Vec<String>,
    /// What the reader noticed and did (e.g. times rebuilt from the frame interval).
    pub notes: Vec<String>,
    /// Files written.
    pub written: Vec<crate::io::WrittenFile>,
}

/// Why an import did not happen.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file (or the options) are wrong: every problem with file, line and column.
    #[error("{0}")]
    Input(#[from] DatasetErrors),
    /// An output exists from something else and `force` was not given, or the filesystem refused.
    #[error("{0}")]
    Output(#[from] OutputError),
    /// The run exists, imported from another file or with other options, and
    /// `force` was not given (decided before the file was read).
    #[error("{0} exists and was not imported from this file with these options; nothing was read or written (rerun with --force to replace it)")]
    Exists(PathBuf),
    /// A usage problem (run name, options that do not fit the format).
    #[error("{0}")]
    Usage(String),
    /// The dataset with the new run does not load: the files were put back.
    #[error("the dataset with the imported run does not pass check, so {written} were put back as they were:\n{errors}")]
    Check {
        /// What was written.
        written: String,
        /// The problems.
        errors: DatasetErrors,
    },
}

/// Read `path` as `format` into springid columns (nothing is written).
pub fn read(format: Format, path: &Path, opts: &Options) -> Result<Imported, DatasetErrors> {
    let mut imported = match format {
        Format::Tracker => tracker::read(path, opts),
        Format::Phyphox => phyphox::read(path, opts),
        Format::Vernier => vendor::read(path, opts, vendor::Vendor::Vernier),
        Format::Pasco => vendor::read(path, opts, vendor::Vendor::Pasco),
        Format::Arduino => arduino::read(path, opts),
        Format::Csv => csvmap::read(path, opts),
    }
    .map_err(DatasetErrors)?;
    check_series(path, &mut imported).map_err(DatasetErrors)?;
    Ok(imported)
}

/// Read a whole file as text (UTF-8; a Latin-1 file, as older Windows
/// software writes "°", is read byte for byte and said so).
fn read_text(path: &Path) -> Result<(String, Vec<u8>, Option<String>), Vec<DataError>> {
    let bytes = crate::io::read_regular(path)
        .map_err(|e| vec![DataError::file(path, format!("cannot read: {e}"))])?;
    let text = match String::from_utf8(bytes.clone()) {
        Ok(s) => (s, None),
        Err(_) => (
            bytes.iter().map(|&b| b as char).collect(),
            Some("not UTF-8: read as Latin-1 (Windows software writes '°' as one byte)".into()),
        ),
    };
    Ok((text.0, bytes, text.1))
}

/// Checks every reader's output must pass: a time column, strictly
/// increasing times, a measurement column, a camera track complete.
fn check_series(path: &Path, imp: &mut Imported) -> Result<(), Vec<DataError>> {
    let mut errors = vec![];
    if imp.time_s.is_empty() && imp.channels.is_empty() {
        errors.push(DataError::file(path, "no samples left to import"));
        return Err(errors);
    }
    if !imp.columns.contains_key(Target::Time.column()) {
        errors.push(DataError::file(path, "no time column mapped"));
    }
    let measured: Vec<Target> = imp
        .channels
        .keys()
        .copied()
        .filter(|t| *t != Target::Time)
        .collect();
    if measured.is_empty() {
        errors.push(DataError::file(
            path,
            "no measurement column mapped: springid needs a stretch, an angle, an angular rate, \
             volts or a camera track (x, y)",
        ));
    }
    let has = |t| imp.channels.contains_key(&t);
    if has(Target::X) != has(Target::Y) {
        errors.push(DataError::file(
            path,
            "a camera track needs both x and y: map the other one",
        ));
    }
    if (has(Target::X) || has(Target::Y))
        && [
            Target::Stretch,
            Target::Angle,
            Target::StretchVolts,
            Target::AngleVolts,
            Target::ThetaDot,
        ]
        .iter()
        .any(|&t| has(t))
    {
        errors.push(DataError::file(
            path,
            "a run carries either a camera track (x, y) or the spring's own sensors, not both: \
             import them as two runs",
        ));
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let t = &imp.time_s;
    let mut found = vec![];
    for k in 1..t.len() {
        if t[k] <= t[k - 1] {
            found.push(DataError::at(
                path,
                imp.lines[k],
                Some("time"),
                if t[k] == t[k - 1] {
                    format!(
                        "duplicate time {} s (also on line {})",
                        t[k],
                        imp.lines[k - 1]
                    )
                } else {
                    format!(
                        "time goes back from {} s (line {}) to {} s: a restart or a second \
                         recording? import the parts as separate runs",
                        t[k - 1],
                        imp.lines[k - 1],
                        t[k]
                    )
                },
            ));
        }
    }
    if found.len() > crate::data::MAX_ERRORS_OF_A_KIND {
        let n = found.len();
        found.truncate(crate::data::MAX_ERRORS_OF_A_KIND);
        found.push(DataError::file(
            path,
            format!(
                "and {} more times out of order",
                n - crate::data::MAX_ERRORS_OF_A_KIND
            ),
        ));
    }
    errors.extend(found);
    if t.len() < crate::data::MIN_RUN_SAMPLES && errors.is_empty() {
        errors.push(DataError::file(
            path,
            format!(
                "only {} usable samples; a run needs at least {}",
                t.len(),
                crate::data::MIN_RUN_SAMPLES
            ),
        ));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// Apply `--scale` and `--offset` to the columns (after conversion to SI).
fn apply_user_adjustments(imp: &mut Imported, opts: &Options) {
    for (target, values) in imp.channels.iter_mut() {
        let (g, o) = (opts.scale_of(*target), opts.offset_of(*target));
        if g != 1.0 || o != 0.0 {
            for v in values.iter_mut() {
                *v = *v * g + o;
            }
            if let Some(c) = imp.columns.get_mut(target.column()) {
                c.push_str(&format!(" (then x {g} + {o} from --scale/--offset)"));
            }
        }
    }
}

/// The run CSV text: source notes as comments, then `time_s` and the columns.
pub fn run_csv_text(imp: &Imported, comments: &[String]) -> String {
    let mut s = String::new();
    for c in comments {
        for line in c.lines() {
            s.push_str("# ");
            s.push_str(line);
            s.push('\n');
        }
    }
    let targets: Vec<Target> = Target::ALL
        .iter()
        .copied()
        .filter(|t| *t != Target::Time && imp.channels.contains_key(t))
        .collect();
    s.push_str("time_s");
    for t in &targets {
        s.push(',');
        s.push_str(t.column());
    }
    s.push('\n');
    for (k, t) in imp.time_s.iter().enumerate() {
        s.push_str(&number(*t));
        for target in &targets {
            s.push(',');
            s.push_str(&number(imp.channels[target][k]));
        }
        s.push('\n');
    }
    s
}

/// A value with 10 decimals (0.1 ns, 0.1 nm, 0.1 nrad: far below any lab
/// instrument), trailing zeros off; large values in full.
fn number(v: f64) -> String {
    let s = format!("{v:.10}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// What a run file records as its origin (a rerun with the same file and
/// options is the same import).
const MADE_FROM: &str = "made_from: ";

/// Where an import goes and how.
#[derive(Debug, Clone)]
pub struct Destination {
    /// Dataset folder (created, with a minimal rig.toml, when missing).
    pub dataset: PathBuf,
    /// Run name (`runs/<run>.csv`).
    pub run: String,
    /// Replace a run imported from something else.
    pub force: bool,
    /// `kind` for the run TOML.
    pub kind: Option<crate::data::RunKind>,
    /// `role` for the run TOML ("estimate" or "validate").
    pub role: Option<String>,
    /// `description` for the run TOML.
    pub description: Option<String>,
}

fn check_run_name(run: &str) -> Result<(), ImportError> {
    let ok = !run.is_empty()
        && !run.starts_with('.')
        && run
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if ok {
        Ok(())
    } else {
        Err(ImportError::Usage(format!(
            "run name '{run}' must be letters, digits, '-', '_' or '.' (it becomes runs/{run}.csv)"
        )))
    }
}

/// Read `source` as `format` and write it into the dataset as a run; then
/// load the dataset to confirm it passes `springid check`.
pub fn import_into(
    format: Format,
    source: &Path,
    dest: &Destination,
    opts: &Options,
) -> Result<ImportReport, ImportError> {
    check_run_name(&dest.run)?;
    // A zero factor turns a column into zeros, a constant that check could
    // take for a reading; no unit conversion is a factor of zero.
    if let Some((target, _)) = opts.scale.iter().find(|(_, g)| *g == 0.0 || !g.is_finite()) {
        return Err(ImportError::Usage(format!(
            "--scale: a factor of zero for {} would erase the column (a sign flip is -1, a unit change e.g. 0.001)",
            target.column()
        )));
    }
    if let Some(role) = &dest.role {
        if role != "estimate" && role != "validate" {
            return Err(ImportError::Usage(format!(
                "--role '{role}' is not 'estimate' or 'validate'"
            )));
        }
    }
    if dest.dataset.exists() && !dest.dataset.is_dir() {
        return Err(ImportError::Usage(format!(
            "{} is not a folder: --into takes a dataset folder",
            dest.dataset.display()
        )));
    }
    let source_bytes = crate::io::read_regular(source)
        .map_err(|e| DatasetErrors(vec![DataError::file(source, format!("cannot read: {e}"))]))?;
    let source_sha256 = sha256_hex(&source_bytes);
    let fingerprint = sha256_hex(
        format!(
            "import {} {} {} {:?} {:?} {:?} {}",
            format.as_str(),
            source_sha256,
            opts.fingerprint_words(),
            dest.kind.map(|k| k.as_str()),
            dest.role,
            dest.description,
            crate::io::toolkit_version()
        )
        .as_bytes(),
    );
    let runs_dir = dest.dataset.join("runs");
    let csv_path = runs_dir.join(format!("{}.csv", dest.run));
    let toml_path = runs_dir.join(format!("{}.toml", dest.run));
    // Decided before any work: a run imported from something else stays
    // unless --force.
    if !dest.force {
        for p in [&csv_path, &toml_path] {
            if let Ok(existing) = std::fs::read_to_string(p) {
                let same = existing
                    .lines()
                    .take(3)
                    .any(|l| l.contains(&format!("{MADE_FROM}{fingerprint}")));
                if !same {
                    return Err(ImportError::Exists(p.clone()));
                }
            }
        }
    }
    let mut imp = read(format, source, opts)?;
    let file_name = source.file_name().map_or_else(
        || source.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut comments = vec![
        format!(
            "imported by springid import {} from {file_name} (sha256 {source_sha256})",
            format.as_str()
        ),
        format!("{MADE_FROM}{fingerprint}"),
    ];
    for (col, how) in &imp.columns {
        comments.push(format!("{col}: {how}"));
    }
    let csv_text = run_csv_text(&imp, &comments);
    let toml_text = run_toml_text(dest, &fingerprint);
    let mut written = vec![];
    // What each file held before (None: it did not exist), to put back if
    // the dataset with the new run does not load.
    let mut before: Vec<(PathBuf, Option<Vec<u8>>)> = vec![];
    let rig_path = dest.dataset.join("rig.toml");
    if !rig_path.exists() {
        let name = dest
            .dataset
            .file_name()
            .map_or("imported".to_string(), |n| n.to_string_lossy().into_owned());
        let text = minimal_rig_toml(&name, format);
        before.push((rig_path.clone(), None));
        let outcome = write_output(&rig_path, text.as_bytes(), false)?;
        written.push(written_file(&rig_path, outcome));
        imp.notes.push(
            "the dataset had no rig.toml: a minimal one was written; fill in [rig] (mass_kg, \
             unstretched_length_m, gravity_m_s2, ...) before fitting"
                .into(),
        );
    }
    before.push((csv_path.clone(), std::fs::read(&csv_path).ok()));
    let outcome = write_output(&csv_path, csv_text.as_bytes(), dest.force)?;
    written.push(written_file(&csv_path, outcome));
    if let Some(text) = toml_text {
        before.push((toml_path.clone(), std::fs::read(&toml_path).ok()));
        let outcome = write_output(&toml_path, text.as_bytes(), dest.force)?;
        written.push(written_file(&toml_path, outcome));
    }
    let report = ImportReport {
        format,
        source: source.display().to_string(),
        source_sha256,
        dataset: dest.dataset.display().to_string(),
        run: dest.run.clone(),
        columns: imp.columns.clone(),
        samples: imp.time_s.len(),
        skipped: imp.skipped.clone(),
        notes: imp.notes.clone(),
        written,
    };
    match crate::data::load_dataset(&dest.dataset) {
        Ok(ds) => Ok(notice::notice_run(&ds, report)),
        Err(errors) => {
            // Put the dataset back as it was: an import that check refuses
            // leaves nothing behind.
            for (path, old) in before.iter().rev() {
                let _ = match old {
                    Some(bytes) => std::fs::write(path, bytes),
                    None => std::fs::remove_file(path),
                };
            }
            Err(ImportError::Check {
                written: report
                    .written
                    .iter()
                    .map(|w| w.path.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
                errors,
            })
        }
    }
}

fn written_file(path: &Path, outcome: WriteOutcome) -> crate::io::WrittenFile {
    crate::io::WrittenFile {
        path: path.display().to_string(),
        outcome,
    }
}

fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn run_toml_text(dest: &Destination, fingerprint: &str) -> Option<String> {
    if dest.kind.is_none() && dest.role.is_none() && dest.description.is_none() {
        return None;
    }
    let mut s = format!("# written by springid import\n# {MADE_FROM}{fingerprint}\n");
    if let Some(k) = dest.kind {
        s.push_str(&format!("kind = \"{}\"\n", k.as_str()));
    }
    if let Some(d) = &dest.description {
        s.push_str(&format!("description = {}\n", toml_string(d)));
    }
    if let Some(r) = &dest.role {
        s.push_str(&format!("role = \"{r}\"\n"));
    }
    Some(s)
}

fn minimal_rig_toml(name: &str, format: Format) -> String {
    let camera = if format == Format::Tracker {
        "\n# A camera track: the marker's place beyond the spring's end (fitted when absent)\n\
         # [camera]\n# marker_m = 0.05\n"
    } else {
        ""
    };
    format!(
        "# written by springid import: fill in what you measured before fitting\n\
         name = {}\n\
         description = \"imported recordings\"\n\
         \n\
         # [rig]\n\
         # mass_kg = 0.5\n\
         # spring_mass_kg = 0.02\n\
         # unstretched_length_m = 0.30\n\
         # gravity_m_s2 = 9.81\n{camera}",
        toml_string(name)
    )
}

/// The reader's result with the columns a plan produced, adjustments applied.
pub(crate) fn finish(mut imp: Imported, opts: &Options, extra_notes: Vec<String>) -> Imported {
    apply_user_adjustments(&mut imp, opts);
    imp.notes.extend(extra_notes);
    imp
}
