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
    assert!(page.contains("<td>run 1</td><td class=\"num\">172.83 ± 0.12</td>"));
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
