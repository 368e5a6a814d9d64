//! Small helpers over roxmltree nodes for the CommonRoad reader: child lookup and numeric values
//! given as `<exact>` or as an `<intervalStart>`/`<intervalEnd>` pair (taken at the midpoint).

use roxmltree::Node;

/// Why an obstacle was not read: skipped on purpose (a note), or bad input (an error).
#[derive(Debug)]
pub enum Problem {
    Skip(String),
    Bad(String),
}

impl Problem {
    pub fn bad(m: &str) -> Problem {
        Problem::Bad(m.to_string())
    }
}

/// The first child element of `node` named `name`.
pub fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children().find(|n| n.has_tag_name(name))
}

/// A finite number from the text of an element.
pub fn number(node: Node) -> Result<f64, String> {
    let text = node.text().unwrap_or("").trim();
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!(
            "<{}> is {v}, not a finite number",
            node.tag_name().name()
        )),
        Err(_) => Err(format!(
            "<{}> `{text}` is not a number",
            node.tag_name().name()
        )),
    }
}

/// The number in child element `name` of `node`.
pub fn f64_child(node: Node, name: &str) -> Result<f64, String> {
    number(child(node, name).ok_or_else(|| format!("no <{name}>"))?)
}

/// A state value: `<exact>`, or the midpoint of `<intervalStart>`/`<intervalEnd>`.
pub fn value_of(node: Node) -> Result<f64, String> {
    if let Some(e) = child(node, "exact") {
        return number(e);
    }
    match (child(node, "intervalStart"), child(node, "intervalEnd")) {
        (Some(a), Some(b)) => {
            let (a, b) = (number(a)?, number(b)?);
            if a > b {
                return Err(format!("the interval [{a}, {b}] is empty"));
            }
            Ok(0.5 * (a + b))
        }
        _ => Err("neither <exact> nor <intervalStart>/<intervalEnd>".into()),
    }
}
