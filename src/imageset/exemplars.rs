//! `exemplars.ron`: hand-picked exemplar images per semantic category (thesis ch. 6,
//! Table "exemplars"), parsed in file order and checked against the set's names.

use std::fmt;
use std::path::Path;

use serde::de::{Deserialize, Deserializer, MapAccess, Visitor};

use super::error::ImageSetError;

/// One semantic category (e.g. `screen`) and its exemplar images.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Category {
    /// The category name, as written in `exemplars.ron`.
    pub name: String,
    /// Its exemplars: indices into [`ImageSet::names`](super::ImageSet::names), in file order.
    pub nodes: Vec<usize>,
}

/// The exemplar categories of a set, in `exemplars.ron` file order. Each image is an
/// exemplar of at most one category; every category has at least one exemplar.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exemplars {
    categories: Vec<Category>,
}

impl Exemplars {
    /// Parses `exemplars.ron` from bytes against the sorted image `names` of a set (the same
    /// checks as [`crate::imageset::ImageSet::open`]; `path` only names the file in errors).
    ///
    /// # Errors
    /// [`ImageSetError`] naming the file, line, category or image.
    pub fn from_bytes(
        bytes: &[u8],
        path: &Path,
        names: &[String],
    ) -> Result<Exemplars, ImageSetError> {
        parse_bytes(bytes, path, names)
    }

    /// The categories, in file order.
    pub fn categories(&self) -> &[Category] {
        &self.categories
    }

    /// The category named `name`, if any.
    pub fn category(&self, name: &str) -> Option<&Category> {
        self.categories.iter().find(|c| c.name == name)
    }

    /// The index (into [`Exemplars::categories`]) of the category that image `node` is an
    /// exemplar of, if any.
    ///
    /// # Complexity
    /// O(e) for e exemplars in all.
    pub fn category_of(&self, node: usize) -> Option<usize> {
        self.categories.iter().position(|c| c.nodes.contains(&node))
    }
}

/// A RON map read entry by entry, so file order and repeated keys survive (ron's own `Map`
/// may sort or merge keys).
struct OrderedMap(Vec<(String, Vec<String>)>);

impl<'de> Deserialize<'de> for OrderedMap {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OrderedMap;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from category name to a list of image names")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<OrderedMap, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Vec<String>>()? {
                    out.push((k, v));
                }
                Ok(OrderedMap(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Parses `exemplars.ron` at `path` against the sorted image `names`.
///
/// # Complexity
/// O(b + e log n) time for a b-byte file of e exemplar names; O(b + n) space.
pub(crate) fn parse(path: &Path, names: &[String]) -> Result<Exemplars, ImageSetError> {
    let bytes = super::scan::read_input(path)?;
    parse_bytes(&bytes, path, names)
}

/// [`parse`] on the bytes of `exemplars.ron` (named `path` in errors).
pub(crate) fn parse_bytes(
    bytes: &[u8],
    path: &Path,
    names: &[String],
) -> Result<Exemplars, ImageSetError> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let map: OrderedMap =
        ron::Options::default()
            .from_bytes(bytes)
            .map_err(|e| ImageSetError::ExemplarsSyntax {
                path: path.to_path_buf(),
                line: e.span.start.line,
                col: e.span.start.col,
                message: e.code.to_string(),
            })?;

    // Category index of each image's first listing, or usize::MAX.
    let mut owner = vec![usize::MAX; names.len()];
    let mut categories: Vec<Category> = Vec::with_capacity(map.0.len());
    for (name, images) in map.0 {
        if categories.iter().any(|c| c.name == name) {
            return Err(ImageSetError::ExemplarsDuplicateCategory {
                path: path.to_path_buf(),
                category: super::error::shorten(&name),
            });
        }
        if images.is_empty() {
            return Err(ImageSetError::ExemplarsEmptyCategory {
                path: path.to_path_buf(),
                category: super::error::shorten(&name),
            });
        }
        let c = categories.len();
        let mut nodes = Vec::with_capacity(images.len());
        for image in images {
            let Ok(i) = names.binary_search(&image) else {
                return Err(ImageSetError::ExemplarsUnknownImage {
                    path: path.to_path_buf(),
                    category: super::error::shorten(&name),
                    name: super::error::shorten(&image),
                });
            };
            if owner[i] == c {
                return Err(ImageSetError::ExemplarsRepeated {
                    path: path.to_path_buf(),
                    category: super::error::shorten(&name),
                    name: super::error::shorten(&image),
                });
            }
            if owner[i] != usize::MAX {
                return Err(ImageSetError::ExemplarsTwoCategories {
                    path: path.to_path_buf(),
                    name: super::error::shorten(&image),
                    first: categories[owner[i]].name.clone(),
                    second: super::error::shorten(&name),
                });
            }
            owner[i] = c;
            nodes.push(i);
        }
        categories.push(Category { name, nodes });
    }
    Ok(Exemplars { categories })
}
