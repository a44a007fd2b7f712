//! [`ImageSetError`]: everything that can be wrong with an image-set folder, each with the
//! file / line / value at fault and how to fix it.

use std::fmt;
use std::path::PathBuf;

/// A `width x height` pair as shown in messages (`100x80`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Size {
    /// `width x height`.
    pub fn new(width: u32, height: u32) -> Size {
        Size { width, height }
    }
}

impl fmt::Display for Size {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.width, self.height)
    }
}

/// Errors opening an image set or loading its pixels.
///
/// Every message names the offending file (and line, column or value where there is one)
/// and says how to fix it. `docs/imageset-format.md` lists each with an example.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum ImageSetError {
    /// The set folder does not exist.
    #[error(
        "image set folder {} does not exist; to fix this, pass the folder that holds `images/`",
        path.display()
    )]
    MissingFolder {
        /// The path given.
        path: PathBuf,
    },

    /// The set path is not a folder.
    #[error(
        "{} is not a folder; to fix this, pass the image set folder (the one that holds `images/`), \
         not a file in it",
        path.display()
    )]
    NotAFolder {
        /// The path given.
        path: PathBuf,
    },

    /// The set folder has no `images/` subfolder.
    #[error(
        "no `images/` folder in {}; to fix this, put the images in {}/images/ (one subfolder per \
         camera view, or the images directly for a one-view set)",
        root.display(), root.display()
    )]
    NoImagesFolder {
        /// The set folder.
        root: PathBuf,
    },

    /// `images/` (or every view folder) holds no image.
    #[error(
        "the image set has no images: {} {}; to fix this, add the images (one file per \
         configuration, e.g. 00000.png)",
        dir.display(), detail
    )]
    EmptySet {
        /// The folder found empty.
        dir: PathBuf,
        /// What was found instead.
        detail: String,
    },

    /// `images/` holds both view folders and loose images.
    #[error(
        "{} mixes view folders and loose images (folder `{}/`, image `{}`); to fix this, either \
         move every image into a view folder (images/<view>/<name>) or, for a one-view set, \
         remove the folders",
        dir.display(), folder, file
    )]
    MixedLayout {
        /// The `images/` folder.
        dir: PathBuf,
        /// The first view folder.
        folder: String,
        /// The first loose image.
        file: String,
    },

    /// A folder or file could not be read.
    #[error("cannot read {}: {source}; to fix this, check that it exists and is readable", path.display())]
    Io {
        /// The path being read.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },

    /// A file or folder name is not valid UTF-8.
    #[error(
        "the name of {} is not valid UTF-8; to fix this, rename it (image names must be text, \
         as they appear in poses.csv and exemplars.ron)",
        path.display()
    )]
    NonUtf8Name {
        /// The path (shown lossily).
        path: PathBuf,
    },

    /// An input named like an image or set file is a FIFO, socket, device or folder: it is
    /// refused without being opened (reading a FIFO would block).
    #[error(
        "{} is {kind}, not a regular file; to fix this, replace it with the real file or remove it",
        path.display()
    )]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is ("a FIFO (named pipe)", "a socket", ...).
        kind: &'static str,
    },

    /// An image file is empty or ends before its data does.
    #[error(
        "image {} is truncated or empty ({bytes} bytes): its data ends early; to fix this, copy \
         or render the file again (or remove it and its rows)",
        path.display()
    )]
    TruncatedImage {
        /// The image file.
        path: PathBuf,
        /// Its length in bytes.
        bytes: u64,
    },

    /// An image file holds data of another format than its name says (JPEG bytes in a `.png`).
    #[error(
        "{} holds {format} data, not {ext_upper}: convert it, e.g. `convert '{shown}' 'PNG:{shown}'` \
         (ImageMagick; `mogrify -format png` would not rename it) or re-export it as PNG",
        path.display(),
        shown = path.display(),
        ext_upper = ext.to_uppercase()
    )]
    MislabelledImage {
        /// The image file.
        path: PathBuf,
        /// The format its content has.
        format: String,
        /// The extension its name has.
        ext: String,
    },

    /// An image's header could not be read at open time (truncated, corrupt, not an image).
    #[error(
        "cannot read the image header of {}: {source}; to fix this, replace or remove the file \
         (it may be truncated or not an image)",
        path.display()
    )]
    UnreadableImage {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },

    /// An image is larger than the decoder's memory limit (512 MiB decoded per image).
    #[error(
        "image {} is too large to decode ({source}); to fix this, downscale the images before \
         use (at most 512 MiB decoded per image)",
        path.display()
    )]
    ImageTooLarge {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },

    /// An image is in a format whose decoder is not compiled into this build (only PNG is).
    #[error(
        "{}: image format {format} is not supported in this build (only PNG decoding is compiled \
         in); to fix this, convert the set to PNG (e.g. `mogrify -format png *.{ext}`)",
        path.display()
    )]
    UnsupportedFormat {
        /// The image file.
        path: PathBuf,
        /// The format detected (from the content or the extension).
        format: String,
        /// The file's extension, for the hint.
        ext: String,
    },

    /// An image could not be decoded while loading pixels.
    #[error(
        "cannot decode image {}: {source}; to fix this, replace the file (its header was fine \
         but the pixel data is corrupt)",
        path.display()
    )]
    DecodeFailed {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },

    /// An image's size changed between `open` and loading it.
    #[error(
        "image {} is {found} but was {expected} when the set was opened; to fix this, do not \
         change the set while it is in use, then open it again",
        path.display()
    )]
    ImageChanged {
        /// The image file.
        path: PathBuf,
        /// The size recorded at open.
        expected: Size,
        /// The size decoded.
        found: Size,
    },

    /// Two images of one view differ in size.
    #[error(
        "images in {} differ in size: {} is {first_size} but {} is {size}; to fix this, render \
         or resize every image of a view to the same size",
        dir.display(), first.display(), path.display()
    )]
    SizeMismatch {
        /// The view folder.
        dir: PathBuf,
        /// The view's first image (by name).
        first: PathBuf,
        /// Its size.
        first_size: Size,
        /// The first image of another size.
        path: PathBuf,
        /// Its size.
        size: Size,
    },

    /// An image name present in one view is missing from another.
    #[error(
        "image `{name}` is in {} but missing from {} ({count} name(s) missing there); to fix \
         this, give every view the same image names (one image per configuration per view)",
        present_in.display(), missing_from.display()
    )]
    NameMissing {
        /// The missing name.
        name: String,
        /// A view folder that has it.
        present_in: PathBuf,
        /// The view folder that lacks it.
        missing_from: PathBuf,
        /// How many names that folder lacks.
        count: usize,
    },

    /// `poses.csv` is not valid CSV text (e.g. invalid UTF-8).
    #[error("{} line {line}: {message}; to fix this, save the file as UTF-8 CSV", path.display())]
    PosesCsv {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: u64,
        /// The CSV reader's message.
        message: String,
    },

    /// `poses.csv` has no header, or its first column is not `image`, or a column is unnamed.
    #[error(
        "{} line 1: bad header: {problem}; to fix this, start the file with a header line \
         `image,<param>,...` (e.g. `image,shoulder_deg,elbow_deg`)",
        path.display()
    )]
    PosesHeader {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },

    /// Two `poses.csv` columns have the same name.
    #[error(
        "{} line 1: parameter column `{column}` appears twice (columns {first} and {second}); to \
         fix this, rename or remove one of them",
        path.display()
    )]
    PosesDuplicateColumn {
        /// The file.
        path: PathBuf,
        /// The repeated name.
        column: String,
        /// Its first column number (1-based).
        first: usize,
        /// Its second column number (1-based).
        second: usize,
    },

    /// Two `poses.csv` rows name the same image.
    #[error(
        "{} line {line}: image `{name}` already has a row on line {first_line}; to fix this, \
         keep one row per image",
        path.display()
    )]
    PosesDuplicateRow {
        /// The file.
        path: PathBuf,
        /// The image name.
        name: String,
        /// The line of its first row.
        first_line: u64,
        /// The line of the repeat.
        line: u64,
    },

    /// A `poses.csv` row names an image that is not in the set.
    #[error(
        "{} line {line}: image `{name}` is not in images/; to fix this, correct the name (it is \
         the file name with its extension, case-sensitive) or remove the row",
        path.display()
    )]
    PosesUnknownImage {
        /// The file.
        path: PathBuf,
        /// The line.
        line: u64,
        /// The unknown name.
        name: String,
    },

    /// Some images have no `poses.csv` row.
    #[error(
        "{}: image `{name}` has no row ({count} image(s) without a row); to fix this, add a row \
         for every image",
        path.display()
    )]
    PosesMissingRows {
        /// The file.
        path: PathBuf,
        /// The first image without a row.
        name: String,
        /// How many images lack a row.
        count: usize,
    },

    /// A `poses.csv` row has the wrong number of fields.
    #[error(
        "{} line {line}: {found} field(s) but the header has {expected}; to fix this, give every \
         row one value per header column",
        path.display()
    )]
    PosesFieldCount {
        /// The file.
        path: PathBuf,
        /// The line.
        line: u64,
        /// The header's field count.
        expected: usize,
        /// This row's field count.
        found: usize,
    },

    /// A `poses.csv` value is not a finite number.
    #[error(
        "{} line {line}, column `{column}`: `{value}` is not a finite number; to fix this, write \
         a decimal number such as 12.5 or -3e-2",
        path.display()
    )]
    PosesValue {
        /// The file.
        path: PathBuf,
        /// The line.
        line: u64,
        /// The column name.
        column: String,
        /// The offending text.
        value: String,
    },

    /// `joints.ron` is not valid RON, or not a map from column names to joint entries.
    #[error(
        "{}:{line}:{col}: {message}; to fix this, write a RON map from poses.csv column to its \
         joint, e.g. {{\"q1_deg\": (min: -165, max: 165), \"q2_deg\": (wraps: true)}}",
        path.display()
    )]
    JointsSyntax {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// The column (1-based).
        col: usize,
        /// RON's message.
        message: String,
    },

    /// `joints.ron` names a column `poses.csv` does not have.
    #[error(
        "{}: column `{column}` is not in poses.csv (its columns: {columns}); to fix this, \
         correct the name or remove the entry",
        path.display()
    )]
    JointsUnknownColumn {
        /// The file.
        path: PathBuf,
        /// The unknown column.
        column: String,
        /// The columns `poses.csv` has, comma separated.
        columns: String,
    },

    /// A `joints.ron` entry is inconsistent (half limits, min >= max, more than a turn,
    /// limits on a wrapping column, a wrapping linear column, a repeated column).
    #[error("{}: column `{column}`: {problem}", path.display())]
    JointsBadEntry {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// What is wrong and how to fix it.
        problem: String,
    },

    /// A `poses.csv` value lies outside the limits `joints.ron` declares for its column.
    #[error(
        "{} line {line}, column `{column}`: {value} is outside the limits {}..{} given in \
         joints.ron; to fix this, widen the limits or correct the pose",
        path.display(),
        limits[0],
        limits[1]
    )]
    JointsSampleOutside {
        /// `poses.csv`.
        path: PathBuf,
        /// The line of the row.
        line: u64,
        /// The column.
        column: String,
        /// The value.
        value: f64,
        /// The limits `joints.ron` declares.
        limits: Box<[f64; 2]>,
    },

    /// `exemplars.ron` is not valid RON, or not a map from names to lists of names.
    #[error(
        "{}:{line}:{col}: {message}; to fix this, write a RON map from category to image names, \
         e.g. {{\"screen\": [\"00012.png\", \"00018.png\"]}}",
        path.display()
    )]
    ExemplarsSyntax {
        /// The file.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// The column (1-based).
        col: usize,
        /// RON's message.
        message: String,
    },

    /// An exemplar names an image that is not in the set.
    #[error(
        "{}: category `{category}` lists image `{name}`, which is not in images/; to fix this, \
         correct the name (file name with extension, case-sensitive) or remove it",
        path.display()
    )]
    ExemplarsUnknownImage {
        /// The file.
        path: PathBuf,
        /// The category.
        category: String,
        /// The unknown name.
        name: String,
    },

    /// One image is an exemplar of two categories.
    #[error(
        "{}: image `{name}` is an exemplar of both `{first}` and `{second}`; to fix this, keep it \
         in one category",
        path.display()
    )]
    ExemplarsTwoCategories {
        /// The file.
        path: PathBuf,
        /// The image name.
        name: String,
        /// The category listing it first.
        first: String,
        /// The other category.
        second: String,
    },

    /// One category lists an image twice.
    #[error(
        "{}: category `{category}` lists image `{name}` twice; to fix this, remove the repeat",
        path.display()
    )]
    ExemplarsRepeated {
        /// The file.
        path: PathBuf,
        /// The category.
        category: String,
        /// The image name.
        name: String,
    },

    /// A category has no exemplars.
    #[error(
        "{}: category `{category}` has no exemplars; to fix this, list at least one image for \
         it or remove it",
        path.display()
    )]
    ExemplarsEmptyCategory {
        /// The file.
        path: PathBuf,
        /// The category.
        category: String,
    },

    /// A category appears twice.
    #[error(
        "{}: category `{category}` appears twice; to fix this, merge the two lists into one entry",
        path.display()
    )]
    ExemplarsDuplicateCategory {
        /// The file.
        path: PathBuf,
        /// The category.
        category: String,
    },

    /// A background, obstacle-scene or mask image differs in size from its view.
    #[error(
        "{} is {found} but the images of view {view} are {expected}; to fix this, render it at \
         the view's size",
        path.display()
    )]
    SceneSize {
        /// The file.
        path: PathBuf,
        /// The view, as `images/<view>/`.
        view: String,
        /// The view's image size.
        expected: Size,
        /// The file's size.
        found: Size,
    },

    /// Two files in `background/` or `obstacle_scene/` are candidates for one view.
    #[error(
        "{} and {} are both images for view {view}; to fix this, keep one (a one-view set's \
         folder holds exactly one image; otherwise one `<view>.png` per view)",
        first.display(), second.display()
    )]
    SceneAmbiguous {
        /// The view, as `images/<view>/`.
        view: String,
        /// The first candidate.
        first: PathBuf,
        /// The second candidate.
        second: PathBuf,
    },

    /// A view's mask folder lacks masks for some images.
    #[error(
        "{} has no mask for image `{name}` ({count} mask(s) missing); to fix this, give the mask \
         folder one mask per image, with the image's file name",
        dir.display()
    )]
    MaskMissing {
        /// The mask folder.
        dir: PathBuf,
        /// The first image without a mask.
        name: String,
        /// How many are missing.
        count: usize,
    },

    /// A mask file names no image of its view.
    #[error(
        "mask {} matches no image of view {view}; to fix this, name each mask exactly as its \
         image (same file name) or remove it",
        path.display()
    )]
    MaskUnknown {
        /// The mask file.
        path: PathBuf,
        /// The view, as `images/<view>/`.
        view: String,
    },

    /// A downscale factor of 0.
    #[error("downscale factor 0 is invalid; to fix this, use 1 (no downscale) or more")]
    BadDownscale,

    /// A downscale factor larger than a view's width or height.
    #[error(
        "downscale factor {factor} is larger than view {view} ({size}), which would leave no \
         pixels; to fix this, use a factor of at most {max}"
    )]
    DownscaleTooLarge {
        /// The view, as `images/<view>/`.
        view: String,
        /// The view's size.
        size: Size,
        /// The factor asked for.
        factor: u32,
        /// The largest usable factor.
        max: u32,
    },

    /// A view or configuration index out of range.
    #[error(
        "no image at view {view}, index {index}: the set has {views} view(s) and {len} \
         configuration(s); to fix this, use indices below those counts"
    )]
    NoSuchImage {
        /// The view index asked for.
        view: usize,
        /// The configuration index asked for.
        index: usize,
        /// Number of views.
        views: usize,
        /// Number of configurations.
        len: usize,
    },

    /// The pixel matrix does not fit in memory.
    #[error(
        "cannot allocate {bytes} bytes for the pixel matrix; to fix this, use a larger downscale \
         factor, grayscale, or fewer images"
    )]
    OutOfMemory {
        /// The bytes asked for (`u128` so an overflowing product can be shown).
        bytes: u128,
    },
}

/// `s` for an error message: at most 80 characters, else its first 80 and "…" with its length
/// (a 50 MB CSV field is not echoed whole).
pub(crate) fn shorten(s: &str) -> String {
    const KEEP: usize = 80;
    match s.char_indices().nth(KEEP) {
        None => s.to_string(),
        Some((at, _)) => format!("{}… ({} bytes in all)", &s[..at], s.len()),
    }
}
