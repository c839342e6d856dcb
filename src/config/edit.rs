//! Edits of a scenario's TOML by dotted key paths, for the studies that run one scenario
//! under many settings (`bpm calibrate`, `bpm discrepancy`).
//!
//! A path is a list of segments joined by dots: table keys (`ucs.platen_speed`), array
//! indices (`particles_csv.0.file`), or, inside an array of tables, the element whose `name`
//! or `material` is the segment (`material.granite.density`, `bond.rock.tensile_strength`,
//! `breakage.granite.e_inf`).

/// Finds the node a path points at, creating nothing; `Err` says which segment failed.
fn node_mut<'a>(doc: &'a mut toml::Table, path: &str) -> Result<(&'a mut toml::Table, String), String> {
    let segs: Vec<&str> = path.split('.').collect();
    if segs.iter().any(|s| s.is_empty()) {
        return Err(format!("`{path}` is not a dotted key path"));
    }
    let (last, parents) = segs.split_last().expect("non-empty");
    let mut table = doc;
    let mut walked = String::new();
    let mut k = 0;
    while k < parents.len() {
        let seg = parents[k];
        walked = if walked.is_empty() { seg.to_string() } else { format!("{walked}.{seg}") };
        let value = table.get_mut(seg).ok_or_else(|| format!("the scenario has no `{walked}`"))?;
        table = match value {
            toml::Value::Table(t) => t,
            toml::Value::Array(items) => {
                // The next segment picks the element.
                k += 1;
                let pick = *parents.get(k).unwrap_or(last);
                if k == parents.len() {
                    return Err(format!("`{path}`: `{walked}` is a list; name an element (index, name or material) and then a key"));
                }
                let found = match pick.parse::<usize>() {
                    Ok(i) => items.get_mut(i),
                    Err(_) => items.iter_mut().find(|v| v.as_table().is_some_and(|t| [t.get("name"), t.get("material")].iter().any(|x| x.and_then(|x| x.as_str()) == Some(pick)))),
                };
                walked = format!("{walked}.{pick}");
                match found {
                    Some(toml::Value::Table(t)) => t,
                    _ => return Err(format!("the scenario has no element `{walked}`")),
                }
            }
            _ => return Err(format!("`{walked}` is a value, not a table")),
        };
        k += 1;
    }
    Ok((table, last.to_string()))
}

/// Sets a number at `path`. The key must exist already (a misspelt path is an error, not a
/// new key); an integer key stays an integer when the value is whole.
pub fn set_number(doc: &mut toml::Table, path: &str, value: f64) -> Result<(), String> {
    let (table, key) = node_mut(doc, path)?;
    let new = match table.get(&key) {
        Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() < 9e15 => toml::Value::Integer(value as i64),
        Some(toml::Value::Integer(_)) => return Err(format!("`{path}` is an integer; {value} is not")),
        Some(toml::Value::Float(_)) => toml::Value::Float(value),
        Some(other) => return Err(format!("`{path}` is a {}, not a number", other.type_str())),
        None => return Err(format!("the scenario has no `{path}`")),
    };
    table.insert(key, new);
    Ok(())
}

/// Sets any value at `path`, creating the last key if needed (for switches the scenario may
/// not have yet, such as `bond.rock.rate_strength`).
pub fn set_value(doc: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let (table, key) = node_mut(doc, path)?;
    table.insert(key, value);
    Ok(())
}

/// Reads a number at `path`.
pub fn get_number(doc: &mut toml::Table, path: &str) -> Option<f64> {
    let (table, key) = node_mut(doc, path).ok()?;
    match table.get(&key)? {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_reach_tables_indices_and_named_elements() {
        let mut doc: toml::Table = "[ucs]\nplaten_speed = 0.1\n[simulation]\nseed = 3\n[[material]]\nname = \"rock\"\ndensity = 2650.0\n[[bond]]\nmaterial = \"rock\"\ntensile_strength = 1.0\n[[particles_csv]]\nfile = \"a.csv\"\n".parse().unwrap();
        set_number(&mut doc, "ucs.platen_speed", 0.4).unwrap();
        set_number(&mut doc, "simulation.seed", 7.0).unwrap();
        set_number(&mut doc, "material.rock.density", 2000.0).unwrap();
        set_number(&mut doc, "bond.0.tensile_strength", 5.0).unwrap();
        set_value(&mut doc, "particles_csv.0.file", toml::Value::String("b.csv".into())).unwrap();
        assert_eq!(get_number(&mut doc, "ucs.platen_speed"), Some(0.4));
        assert_eq!(doc["simulation"]["seed"].as_integer(), Some(7));
        assert_eq!(get_number(&mut doc, "material.rock.density"), Some(2000.0));
        assert_eq!(get_number(&mut doc, "bond.rock.tensile_strength"), Some(5.0));
        assert_eq!(doc["particles_csv"][0]["file"].as_str(), Some("b.csv"));
        assert!(set_number(&mut doc, "ucs.platen_sped", 1.0).unwrap_err().contains("ucs.platen_sped"));
        assert!(set_number(&mut doc, "material.granite.density", 1.0).unwrap_err().contains("material.granite"));
        assert!(set_number(&mut doc, "simulation.seed", 1.5).is_err());
    }
}
