//! Profiles: the gesture catalog (built in) and profile templates (TOML files in `profiles/`)
//! from which users are created — vocabulary per arm, control-mode mapping and decoder
//! stability parameters.

pub mod catalog;
pub mod template;

pub use catalog::{Catalog, CatalogEntry};
pub use template::ProfileTemplate;
