//! Job ids as a user types them (`campaign run --jobs`, `export --jobs`): a whole id or a unique
//! beginning of one. One home for the match, so that every command takes the same forms and says the
//! same when one matches no id or several.

/// The id each of `wanted` names among `ids`: the id itself, or the one id it begins. An error names what
/// matched no id (with the closest ids) or several (with how many).
pub fn resolve<'a>(wanted: &[String], ids: impl IntoIterator<Item = &'a str> + Clone) -> Result<Vec<String>, String> {
    let mut chosen = Vec::with_capacity(wanted.len());
    for w in wanted {
        let w = w.trim();
        if w.is_empty() {
            return Err("an empty id: give job ids (or unique beginnings of them), separated by commas".into());
        }
        if let Some(exact) = ids.clone().into_iter().find(|id| *id == w) {
            chosen.push(exact.to_string());
            continue;
        }
        let matching: Vec<&str> = ids.clone().into_iter().filter(|id| id.starts_with(w)).collect();
        match matching.as_slice() {
            [one] => chosen.push(one.to_string()),
            [] => {
                return Err(format!("{w}: no job has this id or one beginning so; the closest are {}", closest(w, ids.clone()).join(", ")))
            }
            many => return Err(format!("{w} begins {} job ids ({}, {}, ...): give more of it", many.len(), many[0], many[1])),
        }
    }
    chosen.dedup();
    Ok(chosen)
}

/// The three ids nearest `w`: the longest common beginning, then the most characters in common at the
/// same places.
fn closest<'a>(w: &str, ids: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let score = |id: &str| {
        let prefix = id.chars().zip(w.chars()).take_while(|(a, b)| a == b).count();
        let same = id.chars().zip(w.chars()).filter(|(a, b)| a == b).count();
        (prefix, same)
    };
    let mut ids: Vec<&str> = ids.into_iter().collect();
    ids.sort_by_key(|id| std::cmp::Reverse(score(id)));
    ids.truncate(3);
    ids
}

#[cfg(test)]
mod tests {
    use super::resolve;

    const IDS: [&str; 3] = ["3f9a01bc77d2e410", "3f9b55aa00112233", "c0ffee0012345678"];

    fn wanted(w: &[&str]) -> Vec<String> {
        w.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_whole_id_or_a_unique_beginning_names_one_job() {
        assert_eq!(resolve(&wanted(&["c0ffee0012345678", "3f9a"]), IDS).unwrap(), ["c0ffee0012345678", "3f9a01bc77d2e410"]);
        assert_eq!(resolve(&wanted(&["c0f"]), IDS).unwrap(), ["c0ffee0012345678"]);
    }

    #[test]
    fn a_beginning_of_several_or_of_none_is_refused_with_what_would_do() {
        let several = resolve(&wanted(&["3f9"]), IDS).unwrap_err();
        assert!(several.contains("begins 2 job ids") && several.contains("give more"), "{several}");
        let none = resolve(&wanted(&["3f9a01bc77d2e411"]), IDS).unwrap_err();
        assert!(none.starts_with("3f9a01bc77d2e411: no job") && none.contains("closest are 3f9a01bc77d2e410"), "{none}");
        assert!(resolve(&wanted(&[""]), IDS).is_err());
    }
}
