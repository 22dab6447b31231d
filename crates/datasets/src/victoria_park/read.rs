//! Reading the three files: one parser per file, each checking what the module documentation lists.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

use super::{Detection, GPS_FILE, GpsFix, Log, ODOMETRY_FILE, OdometrySample, SCANS_FILE, Scan};
use crate::file::{display_name, read_bounded};
use crate::limits::{MAX_FILE_BYTES, MAX_LENGTH, MAX_TIME};
use crate::mat::{self, Array, Variable};
use crate::{DatasetError, Warning, WarningKind};

/// Reads the three files from `dir` and checks them (module documentation). Errors name the file as
/// `dir`/name.
pub fn read(dir: &Path) -> Result<Log, DatasetError> {
    let load = |name: &str| -> Result<(Vec<u8>, String), DatasetError> {
        let path = dir.join(name);
        let shown = display_name(&path);
        Ok((read_bounded(&path, &shown, MAX_FILE_BYTES)?, shown))
    };
    let (bytes, odometry_name) = load(ODOMETRY_FILE)?;
    let (odometry, mut warnings) = parse_odometry(&bytes, &odometry_name)?;
    let (bytes, gps_name) = load(GPS_FILE)?;
    let (gps, gps_warnings) = parse_gps(&bytes, &gps_name)?;
    warnings.extend(gps_warnings);
    let (bytes, scans_name) = load(SCANS_FILE)?;
    let parsed = parse_scans(&bytes, &scans_name)?;
    warnings.extend(parsed.warnings);
    check_same_odometry(&odometry, &parsed.odometry, &scans_name)?;
    Ok(Log {
        odometry,
        gps,
        scans: parsed.scans,
        warnings,
    })
}

/// Parses [`ODOMETRY_FILE`]'s bytes (`file` names it in errors).
pub fn parse_odometry(
    bytes: &[u8],
    file: &str,
) -> Result<(Vec<OdometrySample>, Vec<Warning>), DatasetError> {
    let vars = Variables::parse(bytes, file)?;
    let time = vars.vector("time", None)?;
    let n = time.len();
    let speed = vars.vector("speed", Some(("time", n)))?;
    let steering = vars.vector("steering", Some(("time", n)))?;
    let time = vars.times("time", time, 1000.0)?;
    let warnings = duplicate_stamps(&time, file, "time");
    vars.finite("speed", speed)?;
    vars.finite("steering", steering)?;
    let samples = (0..n)
        .map(|i| OdometrySample {
            time: time[i],
            speed: speed[i],
            steering: steering[i],
        })
        .collect();
    Ok((samples, warnings))
}

/// Parses [`GPS_FILE`]'s bytes.
pub fn parse_gps(bytes: &[u8], file: &str) -> Result<(Vec<GpsFix>, Vec<Warning>), DatasetError> {
    let vars = Variables::parse(bytes, file)?;
    let time = vars.vector("timeGps", None)?;
    let n = time.len();
    let x = vars.vector("Lo_m", Some(("timeGps", n)))?;
    let y = vars.vector("La_m", Some(("timeGps", n)))?;
    let time = vars.times("timeGps", time, 1000.0)?;
    let warnings = duplicate_stamps(&time, file, "timeGps");
    vars.lengths("Lo_m", x)?;
    vars.lengths("La_m", y)?;
    let fixes = (0..n)
        .map(|i| GpsFix {
            time: time[i],
            x: x[i],
            y: y[i],
        })
        .collect();
    Ok((fixes, warnings))
}

/// What [`parse_scans`] reads from [`SCANS_FILE`].
#[derive(Clone, Debug, PartialEq)]
pub struct ScansFile {
    pub scans: Vec<Scan>,
    /// Its copy of the odometry (`time` in s, `u` = speed; steering).
    pub odometry: Vec<OdometrySample>,
    pub warnings: Vec<Warning>,
}

/// Parses [`SCANS_FILE`]'s bytes.
pub fn parse_scans(bytes: &[u8], file: &str) -> Result<ScansFile, DatasetError> {
    let vars = Variables::parse(bytes, file)?;
    let stamps = vars.vector("TLsr", None)?;
    let m = stamps.len();
    let stamps = vars.times("TLsr", stamps, 1.0)?;
    let mut warnings = duplicate_stamps(&stamps, file, "TLsr");
    let (dims, cells) = match vars.get("zt")? {
        Array::Cell { dims, cells } => (dims, cells),
        other => return Err(vars.error("zt", format!("is {}, expected a cell array", kind(other)))),
    };
    if !is_vector(dims, m) {
        return Err(vars.error(
            "zt",
            format!("has {dims:?} cells, expected one per `TLsr` stamp ({m})"),
        ));
    }
    let mut scans = Vec::with_capacity(m);
    for (k, (cell, &time)) in cells.iter().zip(&stamps).enumerate() {
        let at = |message: String| vars.error("zt", format!("zt{{{}}} {message}", k + 1));
        let values = match cell {
            Array::Numeric { values, .. } if values.is_empty() => &[][..],
            Array::Numeric { dims, values } if dims.len() == 2 && dims[0] == 3 => values.as_slice(),
            Array::Numeric { dims, .. } => return Err(at(format!("is {dims:?}, expected 3 x M"))),
            other => return Err(at(format!("is {}, expected a numeric matrix", kind(other)))),
        };
        let mut detections = Vec::with_capacity(values.len() / 3);
        for (j, d) in values.chunks_exact(3).enumerate() {
            let (range, bearing, diameter) = (d[0], d[1], d[2]);
            let bad = |what: &str, value: f64, valid: &str| {
                at(format!(
                    "detection {}: {what} {value} must be {valid}",
                    j + 1
                ))
            };
            if !(range.is_finite() && range > 0.0 && range <= MAX_LENGTH) {
                return Err(bad("range", range, "in (0, 1e6] m"));
            }
            if !(bearing.is_finite() && (0.0..=PI).contains(&bearing)) {
                return Err(bad("bearing", bearing, "within the laser's [0, pi] rad"));
            }
            if !(diameter.is_finite() && (0.0..=MAX_LENGTH).contains(&diameter)) {
                return Err(bad("diameter", diameter, "in [0, 1e6] m"));
            }
            detections.push(Detection {
                range,
                bearing: bearing - FRAC_PI_2,
                diameter,
            });
        }
        scans.push(Scan { time, detections });
    }

    let time = vars.vector("time", None)?;
    let n = time.len();
    let time = vars.times("time", time, 1.0)?;
    warnings.extend(duplicate_stamps(&time, file, "time"));
    let u = match vars.get("u")? {
        Array::Numeric { dims, values } if dims.as_slice() == [2, n] => values,
        Array::Numeric { dims, .. } => {
            return Err(vars.error(
                "u",
                format!("is {dims:?}, expected 2 x {n} (speed; steering per `time` stamp)"),
            ));
        }
        other => {
            return Err(vars.error(
                "u",
                format!("is {}, expected a numeric matrix", kind(other)),
            ));
        }
    };
    vars.finite("u", u)?;
    let odometry = (0..n)
        .map(|i| OdometrySample {
            time: time[i],
            speed: u[2 * i],
            steering: u[2 * i + 1],
        })
        .collect();
    Ok(ScansFile {
        scans,
        odometry,
        warnings,
    })
}

/// The odometry copy of [`SCANS_FILE`] must be [`ODOMETRY_FILE`]'s.
fn check_same_odometry(
    odometry: &[OdometrySample],
    copy: &[OdometrySample],
    file: &str,
) -> Result<(), DatasetError> {
    let fail = |variable: &str, message: String| {
        DatasetError::new(
            file,
            0,
            format!("variable `{variable}` {message} ({ODOMETRY_FILE})"),
        )
    };
    if copy.len() != odometry.len() {
        return Err(fail(
            "time",
            format!(
                "has {} stamps, the odometry file {}",
                copy.len(),
                odometry.len()
            ),
        ));
    }
    for (i, (a, b)) in odometry.iter().zip(copy).enumerate() {
        if (a.time - b.time).abs() > 1e-6 {
            return Err(fail(
                "time",
                format!(
                    "[{}] = {} s differs from the odometry's {} s",
                    i + 1,
                    b.time,
                    a.time
                ),
            ));
        }
        if a.speed.to_bits() != b.speed.to_bits() || a.steering.to_bits() != b.steering.to_bits() {
            return Err(fail(
                "u",
                format!(
                    "column {} = ({}, {}) differs from the odometry's ({}, {})",
                    i + 1,
                    b.speed,
                    b.steering,
                    a.speed,
                    a.steering
                ),
            ));
        }
    }
    Ok(())
}

/// One warning for a file's equal consecutive stamps of `variable`, if any.
fn duplicate_stamps(time: &[f64], file: &str, variable: &str) -> Vec<Warning> {
    let equal = time.windows(2).filter(|w| w[0] == w[1]).count();
    if equal == 0 {
        return Vec::new();
    }
    vec![Warning::new(
        file,
        0,
        WarningKind::DuplicateTime,
        format!("variable `{variable}`: {equal} stamps equal to the one before them, kept as read"),
    )]
}

/// The variables of one file, with errors that name it.
struct Variables<'a> {
    file: &'a str,
    vars: Vec<Variable>,
}

impl<'a> Variables<'a> {
    fn parse(bytes: &[u8], file: &'a str) -> Result<Self, DatasetError> {
        Ok(Self {
            file,
            vars: mat::parse(bytes, file)?,
        })
    }

    fn error(&self, variable: &str, message: String) -> DatasetError {
        DatasetError::new(self.file, 0, format!("variable `{variable}` {message}"))
    }

    fn get(&self, name: &str) -> Result<&Array, DatasetError> {
        self.vars
            .iter()
            .find(|v| v.name == name)
            .map(|v| &v.array)
            .ok_or_else(|| self.error(name, "is missing".into()))
    }

    /// A numeric vector (1 x n or n x 1), of the length of `like` when given.
    fn vector(&self, name: &str, like: Option<(&str, usize)>) -> Result<&[f64], DatasetError> {
        let (dims, values) = match self.get(name)? {
            Array::Numeric { dims, values } => (dims, values),
            other => {
                return Err(self.error(
                    name,
                    format!("is {}, expected a numeric vector", kind(other)),
                ));
            }
        };
        if !is_vector(dims, values.len()) {
            return Err(self.error(name, format!("is {dims:?}, expected a vector")));
        }
        if let Some((other, n)) = like
            && values.len() != n
        {
            return Err(self.error(
                name,
                format!("has {} values, `{other}` has {n}", values.len()),
            ));
        }
        Ok(values)
    }

    /// Every value finite.
    fn finite(&self, name: &str, values: &[f64]) -> Result<(), DatasetError> {
        match values.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(self.error(
                name,
                format!("[{}] is {}, expected a finite number", i + 1, values[i]),
            )),
            None => Ok(()),
        }
    }

    /// Finite and within [`MAX_LENGTH`] (positions).
    fn lengths(&self, name: &str, values: &[f64]) -> Result<(), DatasetError> {
        self.finite(name, values)?;
        match values.iter().position(|v| v.abs() > MAX_LENGTH) {
            Some(i) => Err(self.error(
                name,
                format!("[{}] = {} m is beyond ±1e6 m", i + 1, values[i]),
            )),
            None => Ok(()),
        }
    }

    /// Stamps in seconds (the file's unit is `1 / per_second` s): finite, within [`MAX_TIME`], non-decreasing.
    fn times(&self, name: &str, values: &[f64], per_second: f64) -> Result<Vec<f64>, DatasetError> {
        self.finite(name, values)?;
        let time: Vec<f64> = values.iter().map(|v| v / per_second).collect();
        if let Some(i) = time.iter().position(|t| t.abs() > MAX_TIME) {
            return Err(self.error(
                name,
                format!("[{}] = {} s is beyond ±1e10 s", i + 1, time[i]),
            ));
        }
        if let Some(i) = time.windows(2).position(|w| w[1] < w[0]) {
            return Err(self.error(
                name,
                format!(
                    "[{}] = {} s is earlier than the stamp before it ({} s)",
                    i + 2,
                    time[i + 1],
                    time[i]
                ),
            ));
        }
        Ok(time)
    }
}

/// Whether `dims` are those of a vector of `n` values (an empty one: any dimensions with a zero).
fn is_vector(dims: &[usize], n: usize) -> bool {
    let count: usize = dims.iter().product();
    count == n && dims.iter().filter(|&&d| d != 1).count() <= 1
}

fn kind(array: &Array) -> &'static str {
    match array {
        Array::Numeric { .. } => "a numeric array",
        Array::Cell { .. } => "a cell array",
        Array::Unsupported { class } => class,
    }
}
