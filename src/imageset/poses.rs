//! `poses.csv`: the configuration parameters of each image (one row per image name), parsed
//! and validated into a dense n x p matrix in the set's name order.

use std::path::Path;

use super::error::ImageSetError;
use super::pose::PoseParam;

/// The parameters of every configuration, from `poses.csv`, in the [`ImageSet`]'s name
/// order (row `i` belongs to `names()[i]`, whatever the file's row order).
///
/// [`ImageSet`]: super::ImageSet
#[derive(Debug, Clone, PartialEq)]
pub struct Poses {
    params: Vec<PoseParam>,
    /// n x p, row-major.
    values: Vec<f64>,
    n: usize,
}

impl Poses {
    /// Parses `poses.csv` from bytes against the sorted image `names` of a set, with the
    /// optional `joints.ron` bytes (the same checks as [`crate::imageset::ImageSet::open`];
    /// `path` and the joints path only name the files in errors). For callers that hold the
    /// bytes already (an asset loader, the fuzz targets).
    ///
    /// # Errors
    /// [`ImageSetError`] naming the file, line and value.
    pub fn from_bytes(
        csv: &[u8],
        path: &Path,
        names: &[String],
        joints: Option<(&[u8], &Path)>,
    ) -> Result<Poses, ImageSetError> {
        parse_bytes(csv, path, names, joints)
    }

    /// The image names of a `poses.csv` (its `image` column, header skipped), sorted in byte
    /// order without repeats: the configuration names of a set whose folder cannot be listed
    /// (an image set read through an asset loader). Only the CSV syntax is checked here;
    /// [`Poses::from_bytes`] then checks the file against these names as usual.
    ///
    /// # Errors
    /// [`ImageSetError::PosesCsv`] naming the line of a CSV syntax error.
    ///
    /// # Complexity
    /// O(b + n log n) for a b-byte file of n rows.
    pub fn image_names(csv: &[u8], path: &Path) -> Result<Vec<String>, ImageSetError> {
        let lines = Lines::new(csv);
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(csv);
        let mut names = std::collections::BTreeSet::new();
        for record in reader.records().skip(1) {
            let record = record.map_err(|e| csv_error(path, &lines, e))?;
            if let Some(name) = record.get(0).filter(|n| !n.is_empty()) {
                names.insert(name.to_string());
            }
        }
        Ok(names.into_iter().collect())
    }

    /// The parameters (the header's columns after `image`), in file order; each one's kind
    /// comes from its suffix (`_deg`, `_rad`, else linear), its limits and wrap flag from
    /// `joints.ron` or, where that says nothing, from the samples ([`PoseParam::infer`]).
    pub fn params(&self) -> &[PoseParam] {
        &self.params
    }

    /// The parameter values of configuration `i` (one per [`Poses::params`] entry).
    ///
    /// # Panics
    /// If `i >= self.len()` (a programming error, like slice indexing).
    pub fn row(&self, i: usize) -> &[f64] {
        let p = self.params.len();
        &self.values[i * p..(i + 1) * p]
    }

    /// Number of configurations (rows), equal to the set's `len()`.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no rows (never true for a valid set).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The column index of parameter `name` (exact match), if present.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// All values, n x p row-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// Parses `poses.csv` at `path` against the sorted image `names`.
///
/// Fields are trimmed of surrounding blanks, a UTF-8 byte-order mark is ignored, blank lines
/// are skipped; every image must have exactly one row, every value must be a finite number.
///
/// # Complexity
/// O(n p + n log n) time for n rows of p parameters; O(n p) space.
pub(crate) fn parse(
    path: &Path,
    names: &[String],
    joints_path: Option<&Path>,
) -> Result<Poses, ImageSetError> {
    let read = super::scan::read_input;
    let text = read(path)?;
    let joints = match joints_path {
        Some(jp) => Some((read(jp)?, jp)),
        None => None,
    };
    parse_bytes(
        &text,
        path,
        names,
        joints.as_ref().map(|(b, p)| (b.as_slice(), *p)),
    )
}

/// [`parse`] on bytes already read: `text` is `poses.csv` (named `path` in errors), `joints`
/// the bytes of `joints.ron` and its path.
pub(crate) fn parse_bytes(
    text: &[u8],
    path: &Path,
    names: &[String],
    joints: Option<(&[u8], &Path)>,
) -> Result<Poses, ImageSetError> {
    let joints_path = joints.map(|(_, p)| p);
    let lines = Lines::new(text);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text);
    let mut records = reader.records();

    let header = match records.next() {
        None => {
            return Err(ImageSetError::PosesHeader {
                path: path.to_path_buf(),
                problem: "the file is empty".into(),
            });
        }
        Some(r) => r.map_err(|e| csv_error(path, &lines, e))?,
    };
    let first = header.get(0).unwrap_or("");
    if first != "image" {
        return Err(ImageSetError::PosesHeader {
            path: path.to_path_buf(),
            problem: format!(
                "the first column is `{}`, not `image`",
                super::error::shorten(first)
            ),
        });
    }
    let mut params: Vec<PoseParam> = Vec::with_capacity(header.len() - 1);
    for (c, name) in header.iter().enumerate().skip(1) {
        if name.is_empty() {
            return Err(ImageSetError::PosesHeader {
                path: path.to_path_buf(),
                problem: format!("column {} has no name", c + 1),
            });
        }
        if let Some(k) = params.iter().position(|p| p.name == name) {
            return Err(ImageSetError::PosesDuplicateColumn {
                path: path.to_path_buf(),
                column: super::error::shorten(name),
                first: k + 2,
                second: c + 1,
            });
        }
        params.push(PoseParam::from_name(name));
    }
    let p = params.len();
    let n = names.len();
    let mut values = vec![0.0; n * p];
    // Line of each image's row (0 = none yet).
    let mut row_line = vec![0u64; n];

    for record in records {
        let record = record.map_err(|e| csv_error(path, &lines, e))?;
        let line = record.position().map_or(0, |pos| lines.line_at(pos.byte()));
        if record.len() != p + 1 {
            return Err(ImageSetError::PosesFieldCount {
                path: path.to_path_buf(),
                line,
                expected: p + 1,
                found: record.len(),
            });
        }
        let name = record.get(0).unwrap_or("");
        let Ok(i) = names.binary_search_by(|x| x.as_str().cmp(name)) else {
            return Err(ImageSetError::PosesUnknownImage {
                path: path.to_path_buf(),
                line,
                name: super::error::shorten(name),
            });
        };
        if row_line[i] != 0 {
            return Err(ImageSetError::PosesDuplicateRow {
                path: path.to_path_buf(),
                name: super::error::shorten(name),
                first_line: row_line[i],
                line,
            });
        }
        row_line[i] = line;
        for (j, field) in record.iter().skip(1).enumerate() {
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => values[i * p + j] = v,
                _ => {
                    return Err(ImageSetError::PosesValue {
                        path: path.to_path_buf(),
                        line,
                        column: super::error::shorten(&params[j].name),
                        value: super::error::shorten(field),
                    });
                }
            }
        }
    }

    let missing = row_line.iter().filter(|&&l| l == 0).count();
    if let Some(i) = row_line.iter().position(|&l| l == 0) {
        return Err(ImageSetError::PosesMissingRows {
            path: path.to_path_buf(),
            name: names[i].clone(),
            count: missing,
        });
    }
    let columns: Vec<String> = params.iter().map(|q| q.name.clone()).collect();
    let specs = match joints {
        Some((bytes, jp)) => super::joints::parse_bytes(bytes, jp, &columns)?,
        None => vec![None; p],
    };
    let mut column = Vec::with_capacity(n);
    for (j, prm) in params.iter_mut().enumerate() {
        column.clear();
        column.extend((0..n).map(|i| values[i * p + j]));
        *prm = super::joints::column(&prm.name, specs[j].as_ref(), &column);
        if let (Some(spec), Some(_)) = (&specs[j], joints_path)
            && let (Some(lo), Some(hi)) = (spec.min, spec.max)
            && let Some(i) = column.iter().position(|&v| v < lo || v > hi)
        {
            return Err(ImageSetError::JointsSampleOutside {
                path: path.to_path_buf(),
                line: row_line[i],
                column: prm.name.clone(),
                value: column[i],
                limits: Box::new([lo, hi]),
            });
        }
    }
    Ok(Poses { params, values, n })
}

/// Maps byte offsets to 1-based line numbers. csv's own line count points at the blank lines
/// it skips before a record, so a record's line is taken from its byte offset, past those.
struct Lines<'a> {
    text: &'a [u8],
    /// Byte offsets of every `\n`.
    newlines: Vec<usize>,
}

impl<'a> Lines<'a> {
    fn new(text: &'a [u8]) -> Self {
        let newlines = text
            .iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .map(|(i, _)| i)
            .collect();
        Lines { text, newlines }
    }

    /// The line of the first character at or after `byte` that is not a line break.
    fn line_at(&self, byte: u64) -> u64 {
        let mut at = (byte as usize).min(self.text.len());
        while at < self.text.len() && matches!(self.text[at], b'\n' | b'\r') {
            at += 1;
        }
        self.newlines.partition_point(|&n| n < at) as u64 + 1
    }
}

fn csv_error(path: &Path, lines: &Lines<'_>, e: csv::Error) -> ImageSetError {
    let line = e.position().map_or(0, |p| lines.line_at(p.byte()));
    let message = e.to_string();
    match e.into_kind() {
        csv::ErrorKind::Io(source) => ImageSetError::Io {
            path: path.to_path_buf(),
            source,
        },
        _ => ImageSetError::PosesCsv {
            path: path.to_path_buf(),
            line,
            message,
        },
    }
}
