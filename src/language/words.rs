//! Words of a text as goal resolution reads them: lower case, split at anything that is not a
//! letter or a digit, and where a name (a label or an alias) occurs in them, exactly or with a
//! typo.

/// The words of `text`: lower case, split at every character that is not alphanumeric
/// (apostrophes are dropped inside words: "Pete's" is `petes`).
pub fn words(text: &str) -> Vec<String> {
    text.to_lowercase()
        .replace(['\'', '’'], "")
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// Where `name` (already split into [`words`]) occurs in `text` as whole consecutive words:
/// the first word index of every occurrence.
pub fn exact_spans(text: &[String], name: &[String]) -> Vec<usize> {
    if name.is_empty() || name.len() > text.len() {
        return Vec::new();
    }
    (0..=text.len() - name.len())
        .filter(|&i| text[i..i + name.len()] == *name)
        .collect()
}

/// How many edits a name of `chars` letters may differ by and still be read as a typo of it:
/// none below 4 letters, one up to 7, two from 8.
fn typo_allowance(chars: usize) -> usize {
    match chars {
        0..=3 => 0,
        4..=7 => 1,
        _ => 2,
    }
}

/// Where `name` occurs in `text` with a typo: a run of the text's words (as many as the name
/// has, or one fewer or more, so "book shelf" matches `bookshelf`), joined without spaces,
/// within [`typo_allowance`] edits (Damerau-Levenshtein: a swapped pair is one edit) of the
/// name joined the same way, and not equal to it. Returns `(first word, words spanned)`.
pub fn typo_spans(text: &[String], name: &[String]) -> Vec<(usize, usize)> {
    let target: String = name.concat();
    let allowance = typo_allowance(target.chars().count());
    if allowance == 0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for len in name.len().saturating_sub(1).max(1)..=name.len() + 1 {
        if len > text.len() {
            break;
        }
        for i in 0..=text.len() - len {
            let candidate: String = text[i..i + len].concat();
            // Short words never stand for a long name, nor long runs for a short one.
            if candidate.chars().count().abs_diff(target.chars().count()) > allowance {
                continue;
            }
            let d = strsim::damerau_levenshtein(&candidate, &target);
            if d <= allowance && (d > 0 || len != name.len()) {
                out.push((i, len));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(s: &str) -> Vec<String> {
        words(s)
    }

    #[test]
    fn words_are_lower_case_and_split_at_punctuation() {
        assert_eq!(
            w("Go to the TV-stand, please!"),
            ["go", "to", "the", "tv", "stand", "please"]
        );
        assert_eq!(w("Pete's  sofa"), ["petes", "sofa"]);
        assert!(w("  ... ").is_empty());
    }

    #[test]
    fn exact_spans_need_whole_words() {
        assert_eq!(
            exact_spans(&w("go to the drug store"), &w("rug")),
            Vec::<usize>::new()
        );
        assert_eq!(
            exact_spans(&w("the bedside table"), &w("bed")),
            Vec::<usize>::new()
        );
        assert_eq!(
            exact_spans(&w("the bedside table"), &w("bedside table")),
            [1]
        );
        assert_eq!(exact_spans(&w("a chair by the chair"), &w("chair")), [1, 4]);
    }

    #[test]
    fn typos_are_found_within_their_allowance() {
        assert_eq!(
            typo_spans(&w("the refridgerator"), &w("refrigerator")),
            [(1, 1)]
        );
        assert_eq!(typo_spans(&w("the sofaa"), &w("sofa")), [(1, 1)]);
        assert_eq!(typo_spans(&w("the tolet"), &w("toilet")), [(1, 1)]);
        assert_eq!(typo_spans(&w("the book shelf"), &w("bookshelf")), [(1, 2)]);
        // Exact occurrences are not typos; short names allow none; far words do not match.
        assert!(typo_spans(&w("the sofa"), &w("sofa")).is_empty());
        assert!(typo_spans(&w("the rag"), &w("rug")).is_empty());
        assert!(typo_spans(&w("the bed"), &w("desk")).is_empty());
        assert!(typo_spans(&w("the toaster"), &w("toilet")).is_empty());
    }
}
