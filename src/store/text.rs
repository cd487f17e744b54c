//! Free text the clinician types — a user's display name, a day's notes, a recalibration's
//! note, an activation's reason — is printed in one-line tables, CSV cells and the TUI, so the
//! store keeps it to one line of bounded length and says so naming the field.

use super::StoreError;

/// Longest display name, characters.
pub const MAX_NAME_CHARS: usize = 80;
/// Longest note (a day's, a recalibration's), characters.
pub const MAX_NOTE_CHARS: usize = 1000;

/// Refuses `text` (`what` names it in the message) when longer than `max_chars` characters or
/// holding a control character.
pub(super) fn check_line(what: &str, text: &str, max_chars: usize) -> Result<(), StoreError> {
    let chars = text.chars().count();
    if chars > max_chars {
        return Err(StoreError::Invalid(format!(
            "{what} is {chars} characters long; at most {max_chars}"
        )));
    }
    if text.chars().any(char::is_control) {
        return Err(StoreError::Invalid(format!(
            "{what} holds a control character (a line break or tab): write it on one line"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_or_multi_line_text_is_refused_naming_the_field() {
        assert!(check_line("the note", "rest RMS ×1.13 the calibration's", 40).is_ok());
        assert!(check_line("the note", "", 40).is_ok());
        let e = check_line("the note", &"é".repeat(41), 40).unwrap_err();
        assert!(
            e.to_string()
                .contains("the note is 41 characters long; at most 40"),
            "{e}"
        );
        assert!(
            check_line("the note", &"é".repeat(40), 40).is_ok(),
            "characters, not bytes"
        );
        let e = check_line("the name", "a\nb", 40).unwrap_err();
        assert!(
            e.to_string().contains("the name holds a control character"),
            "{e}"
        );
    }
}
