//! Review: what the clinician and the researcher read back from the records — questionnaires
//! and their scoring (the statistics and figures of the study's review build on these).

pub mod questionnaire;
pub mod statistics;
