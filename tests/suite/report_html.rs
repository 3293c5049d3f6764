//! HTML and Markdown builders escape every outside string.

use springid::report::*;

const HOSTILE: [&str; 4] = [
    "<script>alert('x')</script>",
    "a & b",
    "\"><img src=x onerror=alert(1)>",
    "it's <b>bold</b>",
];

#[test]
fn escape_html_replaces_every_special_character() {
    assert_eq!(
        escape_html(r#"<a href="x">Tom & 'Jerry'</a>"#),
        "&lt;a href=&quot;x&quot;&gt;Tom &amp; &#39;Jerry&#39;&lt;/a&gt;"
    );
    assert_eq!(escape_html("plain θ ± 0.1"), "plain θ ± 0.1");
}

#[test]
fn builder_escapes_all_text_inputs() {
    for h in HOSTILE {
        let mut doc = HtmlDoc::new(h);
        doc.section(h)
            .subsection(h)
            .paragraph(h)
            .callout(Callout::Warn, h, h)
            .list(&[h])
            .code_block(h)
            .table(&Table::new([h]).with_row([h]).with_caption(h))
            .details_table(h, &Table::new([h]).with_row([h]))
            .figure_image(h, h, h)
            .footer(h);
        let page = doc.render();
        // The page's own markup has no <script>, <img onerror> or <b>; any
        // occurrence would have come from the hostile text.
        assert!(!page.contains("<script"), "{h}");
        assert!(!page.contains("<img src=x"), "{h}");
        assert!(page.contains(&format!("alt=\"{}\"", escape_html(h))), "{h}");
        assert!(!page.contains("<b>"), "{h}");
        assert!(page.contains(&escape_html(h)), "{h}");
    }
}

#[test]
fn only_our_svg_is_inlined() {
    let mut doc = HtmlDoc::new("t");
    assert!(matches!(
        doc.figure_trusted_svg("<svg><script>alert(1)</script></svg>", "c"),
        Err(ReportError::UntrustedSvg)
    ));
    assert!(matches!(
        doc.figure_trusted_svg("<p>not svg</p>", "c"),
        Err(ReportError::UntrustedSvg)
    ));
    // A hostile dataset name as a panel title is escaped by the SVG backend.
    let p = Panel::new(HOSTILE[0], "time t [s]", HOSTILE[2]).with(Series::line(
        HOSTILE[3],
        vec![0.0, 1.0],
        vec![1.0, 2.0],
        Rgb::BLUE,
    ));
    let svg = render_svg(&FigureSet::single(p)).unwrap();
    assert!(!svg.contains("<script") && !svg.contains("<img") && !svg.contains("<b>"));
    doc.figure_trusted_svg(&svg, HOSTILE[1]).unwrap();
    let page = doc.render();
    assert!(page.contains("<figure>\n<svg"));
    assert!(page.contains("Figure 1.</strong> a &amp; b"));
}

#[test]
fn numeric_columns_are_right_aligned_in_html() {
    let t = Table::new(["name", "k [N/m]"]).with_row(["run 1", "172.83 ± 0.12"]);
    let mut doc = HtmlDoc::new("t");
    doc.table(&t);
    let page = doc.render();
    assert!(page.contains(
        "<td data-label=\"name\"><span>run 1</span></td><td class=\"num\" data-label=\"k [N/m]\"><span>172.83 ± 0.12</span></td>"
    ));
    assert!(page.contains("<th class=\"num\">k [N/m]</th>"));
}

#[test]
fn markdown_table_escapes_pipes_and_markup() {
    let md = markdown_table(
        &["dataset", "value"],
        &[
            vec![HOSTILE[0].to_string(), "1.0".to_string()],
            vec!["a|b\nc".to_string(), "".into()],
        ],
    );
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(lines.len(), 4, "{md}");
    // Every row has exactly the 3 unescaped pipes of a 2-column table.
    for l in &lines {
        let unescaped = l
            .match_indices('|')
            .filter(|(i, _)| *i == 0 || &l[i - 1..*i] != "\\")
            .count();
        assert_eq!(unescaped, 3, "{l}");
    }
    assert!(md.contains("\\<script\\>"));
    assert_eq!(lines[1], "| --- | ---: |");
}

/// Elements HTML closes by itself.
const VOID: [&str; 8] = ["br", "img", "meta", "link", "wbr", "hr", "input", "source"];

/// The tag structure of `page` is balanced: every element closed in order
/// (void elements and `<x/>` excepted). Returns the first problem.
fn well_formed(page: &str) -> Result<(), String> {
    let mut stack: Vec<String> = vec![];
    let mut rest = page;
    let mut at = 0usize;
    while let Some(open) = rest.find('<') {
        at += open;
        rest = &rest[open..];
        if rest.starts_with("<!--") {
            let end = rest
                .find("-->")
                .ok_or(format!("unclosed comment at byte {at}"))?;
            at += end + 3;
            rest = &rest[end + 3..];
            continue;
        }
        let end = rest.find('>').ok_or(format!("unclosed tag at byte {at}"))?;
        let tag = &rest[1..end];
        at += end + 1;
        rest = &rest[end + 1..];
        if tag.starts_with('!') || tag.starts_with('?') {
            continue;
        }
        if tag.contains('<') {
            return Err(format!("'<' inside a tag before byte {at}: <{tag}>"));
        }
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim().to_ascii_lowercase();
            match stack.pop() {
                Some(top) if top == name => {}
                Some(top) => return Err(format!("</{name}> closes <{top}> before byte {at}")),
                None => return Err(format!("</{name}> closes nothing before byte {at}")),
            }
            continue;
        }
        let name = tag
            .split(|c: char| c.is_whitespace() || c == '/')
            .next()
            .unwrap_or_default()
            .to_ascii_lowercase();
        if name.is_empty() {
            return Err(format!("empty tag before byte {at}"));
        }
        if tag.ends_with('/') || VOID.contains(&name.as_str()) {
            continue;
        }
        // Raw-text elements: skip to their end tag.
        if name == "style" || name == "script" {
            let close = format!("</{name}>");
            let end = rest.find(&close).ok_or(format!("unclosed <{name}>"))?;
            at += end + close.len();
            rest = &rest[end + close.len()..];
            continue;
        }
        stack.push(name);
    }
    match stack.last() {
        None => Ok(()),
        Some(top) => Err(format!("<{top}> never closed ({} open)", stack.len())),
    }
}

#[test]
fn the_checker_finds_broken_markup() {
    assert!(well_formed("<p>a<b>c</b></p><br><svg><path d='1'/></svg>").is_ok());
    assert!(well_formed("<p>a<b>c</p></b>").is_err());
    assert!(well_formed("<div><p>x</p>").is_err());
    assert!(well_formed("<p>x</p></div>").is_err());
}

/// Every value of `attr="..."` in `page`.
fn attribute_values<'a>(page: &'a str, attr: &str) -> Vec<&'a str> {
    let key = format!("{attr}=\"");
    page.match_indices(&key)
        .filter_map(|(i, _)| {
            let v = &page[i + key.len()..];
            v.find('"').map(|e| &v[..e])
        })
        .collect()
}

#[test]
fn committed_reports_are_well_formed_and_show_every_figure_they_write() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for dataset in ["craig-2017", "video-rig"] {
        let dir = root.join("reports").join(dataset);
        let page = std::fs::read_to_string(dir.join("index.html")).unwrap();
        if let Err(e) = well_formed(&page) {
            panic!("{dataset}/index.html: {e}");
        }
        // Every file the page or the summary names exists.
        let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
        let md_images: Vec<&str> = md
            .match_indices("](")
            .filter_map(|(i, _)| md[i + 2..].split_once(')').map(|(p, _)| p))
            .collect();
        let named: Vec<&str> = attribute_values(&page, "href")
            .into_iter()
            .chain(attribute_values(&page, "src"))
            .filter(|h| !h.starts_with('#') && !h.contains("://"))
            .chain(md_images.iter().copied())
            .collect();
        assert!(!named.is_empty(), "{dataset}: the page names no files");
        for file in &named {
            assert!(
                dir.join(file).is_file(),
                "{dataset}: {file} is named but missing"
            );
        }
        // Every figure written beside the page is shown on it (inline, with
        // its files linked) and in the summary.
        let ids = attribute_values(&page, "id");
        for entry in std::fs::read_dir(&dir).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            let Some(stem) = name
                .strip_suffix(".svg")
                .or_else(|| name.strip_suffix(".png"))
            else {
                continue;
            };
            assert!(
                ids.contains(&format!("fig-{stem}").as_str()),
                "{dataset}: {name} is written but not shown in index.html"
            );
            assert!(
                named.contains(&name.as_str()),
                "{dataset}: {name} not linked"
            );
            if name.ends_with(".png") {
                assert!(
                    md_images.contains(&name.as_str()),
                    "{dataset}: {name} not in summary.md"
                );
            }
        }
        // Markdown: the summary's own emphasis is not escaped.
        assert!(md.contains("**Conclusion.**"), "{dataset}: escaped bold");
        assert!(!md.contains("\\*\\*"), "{dataset}: escaped bold");
    }
}

#[test]
fn committed_reports_use_one_number_style() {
    // '±' with the unit last; never "+-", "+/-" or a bare exponent on a
    // number with a unit such as "1.75170e2 N/m".
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for dataset in ["craig-2017", "video-rig"] {
        let dir = root.join("reports").join(dataset);
        for file in ["index.html", "summary.md"] {
            let text = std::fs::read_to_string(dir.join(file)).unwrap();
            // Outside the inlined SVG (its path data is not prose).
            let prose: String = text
                .split("<svg")
                .enumerate()
                .map(|(i, part)| {
                    if i == 0 {
                        part
                    } else {
                        part.split_once("</svg>").map_or("", |(_, after)| after)
                    }
                })
                .collect();
            for bad in ["+-", "+/-"] {
                if let Some(i) = prose.find(bad) {
                    let s = prose[..i]
                        .char_indices()
                        .rev()
                        .nth(60)
                        .map_or(0, |(k, _)| k);
                    panic!(
                        "{dataset}/{file}: '{bad}' in '{}'",
                        &prose[s..(i + 40).min(prose.len())]
                    );
                }
            }
            // A number in scientific notation with a unit after it ("1.75170e2 N/m"):
            // the exponent must be engineering (a multiple of 3).
            let b = prose.as_bytes();
            for (i, _) in prose.match_indices('e') {
                if i == 0 || !b[i - 1].is_ascii_digit() {
                    continue;
                }
                let exp: String = prose[i + 1..]
                    .chars()
                    .enumerate()
                    .take_while(|(k, c)| c.is_ascii_digit() || (*k == 0 && *c == '-'))
                    .map(|(_, c)| c)
                    .collect();
                let Ok(e) = exp.parse::<i32>() else { continue };
                let after = &prose[i + 1 + exp.len()..];
                let unit_follows = after
                    .strip_prefix(' ')
                    .and_then(|a| a.chars().next())
                    .is_some_and(|c| c.is_ascii_alphabetic());
                assert!(
                    !unit_follows || e % 3 == 0,
                    "{dataset}/{file}: e{e} before a unit near '{}'",
                    &prose[i.saturating_sub(30)..(i + 20).min(prose.len())]
                );
            }
        }
    }
}

/// The parameter table states each interval's kind, and a parameter that
/// cannot be negative (damping, friction, drag, the bob's offsets and
/// inertias, the spring's mass) never gets an interval reaching below zero:
/// the profile interval, which respects the bound, is shown where the fit
/// has one (the symmetric Wald interval of c_h on hook-rig reached -77e-6).
#[test]
fn committed_reports_never_show_a_negative_interval_for_a_non_negative_parameter() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let non_negative = [
        "c_r", "c_theta", "tau_c", "c_d", "c_h", "d_h", "I_h", "d_cm", "I_cm", "m_s",
    ];
    for dataset in ["craig-2017", "video-rig", "hook-rig"] {
        let md =
            std::fs::read_to_string(root.join("reports").join(dataset).join("summary.md")).unwrap();
        let mut rows = 0;
        for line in md.lines() {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            // | name | estimate | interval (kind) | free |
            if cells.len() != 6
                || !(cells[3].ends_with("(profile)") || cells[3].ends_with("(Wald)"))
            {
                continue;
            }
            rows += 1;
            let name = cells[1].replace("\\_", "_");
            if non_negative.contains(&name.as_str()) {
                assert!(
                    !cells[3].starts_with("[-"),
                    "{dataset}: {name}'s interval reaches below zero: {line}"
                );
            }
        }
        assert!(
            rows > 0,
            "{dataset}: no parameter row states its interval's kind"
        );
    }
}
