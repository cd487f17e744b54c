//! Review: what the clinician and the researcher read back from the records — the study's
//! tables over days ([`report`]), the questionnaires and their scoring, the statistics the
//! paper reports, each table as CSV ([`export`]) or aligned text ([`text`]), and the paper's figures as PNG and SVG
//! ([`figures`]).

pub mod export;
pub mod figures;
pub mod questionnaire;
pub mod report;
pub mod statistics;
pub mod text;

pub use report::{Records, Review, ReviewError};
