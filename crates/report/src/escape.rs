//! Text safe for HTML and Markdown, base64 for data URIs, and the number format the pages use.
//!
//! Everything that comes from logs (file names, ids, rule names, metadata values, error
//! messages) passes through [`html`] before it enters the page, in text and in attributes
//! alike, so a log cannot add markup or script.

/// Escapes `&`, `<`, `>`, `"`, `'` (safe in element text and quoted attribute values).
pub fn html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if c.is_control() && c != '\n' && c != '\t' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// Text for a Markdown table cell: HTML-escaped (Markdown renderers pass raw HTML through),
/// with `|`, backslash, backtick and line breaks neutralised.
pub fn markdown(s: &str) -> String {
    html(s)
        .replace('\\', "\\\\")
        .replace('|', "\\|")
        .replace('`', "\\`")
        .replace(['\n', '\r'], " ")
}

/// Standard base64 with padding (RFC 4648).
pub fn base64(data: &[u8]) -> String {
    use base64::Engine;
    base64::engine::general_purpose::STANDARD.encode(data)
}

/// A number as the pages show it: 4 significant digits (integers in full), thousands
/// separated by commas; `None` and non-finite values as an em dash.
pub fn num(v: Option<f64>) -> String {
    let Some(x) = v.filter(|x| x.is_finite()) else {
        return "\u{2014}".into();
    };
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    let decimals = (3 - mag).clamp(0, 12) as usize;
    let s = format!("{x:.decimals$}");
    group_thousands(&s)
}

/// A count with thousands separated by commas.
pub fn int(n: u64) -> String {
    group_thousands(&n.to_string())
}

fn group_thousands(s: &str) -> String {
    let (sign, rest) = s.strip_prefix('-').map_or(("", s), |r| ("-", r));
    let (int, frac) = rest
        .split_once('.')
        .map_or((rest, None), |(a, b)| (a, Some(b)));
    let mut grouped = String::new();
    for (i, c) in int.chars().enumerate() {
        if i > 0 && (int.len() - i) % 3 == 0 {
            grouped.push(',');
        }
        grouped.push(c);
    }
    match frac {
        Some(f) => format!("{sign}{grouped}.{f}"),
        None => format!("{sign}{grouped}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_escapes_markup_and_quotes() {
        assert_eq!(
            html(r#"<script>alert("x")</script> & 'y'"#),
            "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &#39;y&#39;"
        );
        assert_eq!(html("a\u{0}b"), "a\u{FFFD}b");
        assert_eq!(markdown("a|b\n<i>"), "a\\|b &lt;i&gt;");
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn numbers_have_four_significant_digits() {
        assert_eq!(num(Some(1234.567)), "1,235");
        assert_eq!(num(Some(12.3456)), "12.35");
        assert_eq!(num(Some(0.0123456)), "0.01235");
        assert_eq!(num(Some(-98765.4)), "-98,765");
        assert_eq!(num(Some(3.0)), "3.000");
        assert_eq!(num(Some(0.0)), "0");
        assert_eq!(num(None), "\u{2014}");
        assert_eq!(num(Some(f64::NAN)), "\u{2014}");
        assert_eq!(num(Some(1_234_567.0)), "1,234,567");
        assert_eq!(int(1_234_567), "1,234,567");
        assert_eq!(int(12), "12");
    }
}
