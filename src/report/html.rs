//! A tiny builder for a self-contained HTML report page: no network, no
//! JavaScript, embedded CSS that reads well on screen and in print.
//!
//! Every text argument is HTML-escaped. The only ways to put markup in are
//! the explicitly named [`HtmlDoc::figure_trusted_svg`] (for SVG produced by
//! [`super::plot::render_svg`]) and [`HtmlDoc::raw_trusted_html`].

use super::table::{Align, Table};
use super::ReportError;

/// Escape text for HTML element content and attribute values (`&`, `<`, `>`,
/// `"`, `'`).
pub fn escape_html(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The kind of a highlighted box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub enum Callout {
    /// Neutral note.
    Note,
    /// A check that passed.
    Pass,
    /// A warning / borderline result.
    Warn,
    /// A check that failed.
    Fail,
}

impl Callout {
    fn class(self) -> &'static str {
        match self {
            Callout::Note => "note",
            Callout::Pass => "pass",
            Callout::Warn => "warn",
            Callout::Fail => "fail",
        }
    }
}

/// A report page under construction.
#[derive(Debug, Clone, Default)]
pub struct HtmlDoc {
    title: String,
    blocks: Vec<String>,
    /// (level, id, text) of every heading, for the table of contents.
    headings: Vec<(u8, String, String)>,
    figures: usize,
}

const CSS: &str = r#"
:root { --fg:#1b1b1b; --muted:#5a5a5a; --rule:#d8d8d8; --zebra:#f6f6f6; --accent:#0072b2; }
* { box-sizing: border-box; }
body { font-family: "DejaVu Sans", "Segoe UI", Helvetica, Arial, sans-serif; color: var(--fg);
  line-height: 1.5; max-width: 1100px; margin: 2rem auto; padding: 0 1.5rem; font-size: 16px; }
h1 { font-size: 1.8rem; margin: 0 0 1rem; border-bottom: 2px solid var(--accent); padding-bottom: .3rem; }
h2 { font-size: 1.4rem; margin: 2.2rem 0 .6rem; border-bottom: 1px solid var(--rule); padding-bottom: .2rem; }
h3 { font-size: 1.15rem; margin: 1.6rem 0 .5rem; }
h4 { font-size: 1rem; margin: 1.2rem 0 .4rem; }
/* Model names are long words joined by + and -: a title wraps inside them on a phone. */
h1, h2, h3, h4, nav.toc a { overflow-wrap: anywhere; }
p, ul { margin: .5rem 0 .9rem; }
nav.toc { border: 1px solid var(--rule); padding: .5rem 1rem; margin: 1rem 0 1.5rem; background: #fbfbfb; }
nav.toc ul { margin: .2rem 0; padding-left: 1.2rem; }
nav.toc li.l3 { margin-left: 1.2rem; font-size: .95em; }
a { color: var(--accent); }
table { border-collapse: collapse; margin: .6rem 0 1.2rem; font-size: .93rem; }
caption { caption-side: top; text-align: left; color: var(--muted); padding: .2rem 0 .4rem; }
th, td { border-bottom: 1px solid var(--rule); padding: .3rem .7rem; vertical-align: top; }
th { text-align: left; border-bottom: 2px solid #999; background: #f0f0f0; }
tbody tr:nth-child(even) { background: var(--zebra); }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
td.num { white-space: nowrap; }
/* A table wider than the page scrolls inside its own box, not the page. */
.table-wrap { overflow-x: auto; max-width: 100%; }
figure { margin: 1rem 0 1.6rem; }
figure svg, figure img { display: block; width: 100%; height: auto; border: 1px solid var(--rule); }
/* Figures were laid out with the bundled DejaVu Sans; prefer it when installed. */
figure svg text { font-family: "DejaVu Sans", Verdana, sans-serif; }
figcaption { color: var(--muted); font-size: .92rem; margin-top: .35rem; }
details { margin: .6rem 0 1.2rem; border: 1px solid var(--rule); padding: .3rem .8rem; }
summary { cursor: pointer; font-weight: 600; }
pre { background: #f4f4f4; padding: .6rem .8rem; overflow-x: auto; font-size: .88rem; }
code { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; }
.callout { border-left: 5px solid; padding: .5rem .9rem; margin: .8rem 0; background: #f7f7f7; }
.callout.note { border-color: #56b4e9; }
.callout.pass { border-color: #009e73; background: #eef8f4; }
.callout.warn { border-color: #e69f00; background: #fdf6e6; }
.callout.fail { border-color: #d55e00; background: #fbeee6; }
footer { color: var(--muted); font-size: .85rem; border-top: 1px solid var(--rule); margin-top: 3rem; padding-top: .5rem; }
/* A phone: every table row becomes a card of "heading: value" lines, so no
   column is cut off or hidden behind a scroll bar however many columns the
   table has. The headings come from each cell's data-label. */
@media (max-width: 600px) {
  body { margin: 1rem auto; padding: 0 .8rem; }
  .table-wrap table, .table-wrap tbody, .table-wrap tr, .table-wrap td { display: block; width: 100%; }
  .table-wrap thead { display: none; }
  .table-wrap tr { border: 1px solid var(--rule); margin: 0 0 .6rem; background: #fff; }
  .table-wrap tbody tr:nth-child(even) { background: #fff; }
  .table-wrap td { display: grid; grid-template-columns: minmax(0, 2fr) minmax(0, 3fr); gap: .6rem;
    padding: .25rem .5rem; text-align: left; white-space: normal; overflow-wrap: anywhere; }
  .table-wrap td::before { content: attr(data-label); color: var(--muted); font-weight: 600; }
  .table-wrap td:first-child { background: #f0f0f0; font-weight: 600; }
}
@media print {
  body { max-width: none; margin: 0; font-size: 11pt; }
  nav.toc { display: none; }
  figure, table, .callout { break-inside: avoid; }
  h2, h3 { break-after: avoid; }
  details > *:not(summary) { display: block; }
  a { color: inherit; text-decoration: none; }
}
"#;

fn slug(text: &str, taken: &[(u8, String, String)]) -> String {
    let mut s: String = text
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    s = s
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-");
    if s.is_empty() {
        s = "section".to_string();
    }
    let base = s.clone();
    let mut k = 2;
    while taken.iter().any(|(_, id, _)| *id == s) {
        s = format!("{base}-{k}");
        k += 1;
    }
    s
}

fn table_html(table: &Table) -> String {
    let align = table.column_alignments();
    let class = |j: usize| {
        if align.get(j) == Some(&Align::Right) {
            " class=\"num\""
        } else {
            ""
        }
    };
    let mut h = String::from("<div class=\"table-wrap\"><table>\n");
    if let Some(c) = &table.caption {
        h.push_str(&format!("<caption>{}</caption>\n", escape_html(c)));
    }
    h.push_str("<thead><tr>");
    let headers = table.padded_headers();
    for (j, cell) in headers.iter().enumerate() {
        h.push_str(&format!("<th{}>{}</th>", class(j), escape_html(cell)));
    }
    h.push_str("</tr></thead>\n<tbody>\n");
    for i in 0..table.rows.len() {
        h.push_str("<tr>");
        for (j, cell) in table.padded_row(i).iter().enumerate() {
            let text = escape_html(cell);
            // Long model labels (design+spring-mass+...) may break after a
            // '+' so a table fits the page; numbers never break.
            let text = if align.get(j) == Some(&Align::Right) {
                text
            } else {
                text.replace('+', "+<wbr>")
            };
            // The label and the span are the phone layout's two grid cells.
            h.push_str(&format!(
                "<td{} data-label=\"{}\"><span>{text}</span></td>",
                class(j),
                escape_html(headers.get(j).map_or("", |x| x.trim()))
            ));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table></div>\n");
    h
}

impl HtmlDoc {
    /// A new page; `title` becomes `<title>` and the `<h1>`.
    pub fn new(title: &str) -> Self {
        Self {
            title: title.to_string(),
            ..Self::default()
        }
    }

    /// A heading of `level` 2–4 (clamped; level 1 is the page title), with an
    /// anchor id. Level 2–3 headings are listed in the table of contents.
    pub fn heading(&mut self, level: u8, text: &str) -> &mut Self {
        let level = level.clamp(2, 4);
        let id = slug(text, &self.headings);
        self.blocks.push(format!(
            "<h{level} id=\"{id}\">{}</h{level}>",
            escape_html(text)
        ));
        self.headings.push((level, id, text.to_string()));
        self
    }

    /// A top-level section heading (`<h2>`).
    pub fn section(&mut self, text: &str) -> &mut Self {
        self.heading(2, text)
    }

    /// A sub-section heading (`<h3>`).
    pub fn subsection(&mut self, text: &str) -> &mut Self {
        self.heading(3, text)
    }

    /// A paragraph of plain text; blank lines in `text` start new paragraphs.
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        for para in text.split("\n\n").filter(|p| !p.trim().is_empty()) {
            self.blocks
                .push(format!("<p>{}</p>", escape_html(para.trim())));
        }
        self
    }

    /// A highlighted box (verdicts, warnings) with a bold lead-in and text.
    pub fn callout(&mut self, kind: Callout, lead: &str, text: &str) -> &mut Self {
        self.blocks.push(format!(
            "<div class=\"callout {}\"><strong>{}</strong> {}</div>",
            kind.class(),
            escape_html(lead),
            escape_html(text)
        ));
        self
    }

    /// A bulleted list.
    pub fn list<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        let mut h = String::from("<ul>");
        for it in items {
            h.push_str(&format!("<li>{}</li>", escape_html(it.as_ref())));
        }
        h.push_str("</ul>");
        self.blocks.push(h);
        self
    }

    /// Preformatted text (commands, text reports), monospaced.
    pub fn code_block(&mut self, text: &str) -> &mut Self {
        self.blocks
            .push(format!("<pre><code>{}</code></pre>", escape_html(text)));
        self
    }

    /// A table; numeric columns are right-aligned.
    pub fn table(&mut self, table: &Table) -> &mut Self {
        self.blocks.push(table_html(table));
        self
    }

    /// A table folded inside `<details>` (for long tables), `summary` is the
    /// always-visible line.
    pub fn details_table(&mut self, summary: &str, table: &Table) -> &mut Self {
        self.blocks.push(format!(
            "<details><summary>{}</summary>\n{}</details>",
            escape_html(summary),
            table_html(table)
        ));
        self
    }

    /// A numbered figure from SVG made by this crate's
    /// [`super::plot::render_svg`], inlined without escaping; the caption is
    /// escaped. Refuses anything not starting with `<svg` or containing
    /// `<script` (a guard against passing outside text here by mistake).
    pub fn figure_trusted_svg(
        &mut self,
        svg: &str,
        caption: &str,
    ) -> Result<&mut Self, ReportError> {
        let t = svg.trim_start();
        if !t.starts_with("<svg") || t.to_ascii_lowercase().contains("<script") {
            return Err(ReportError::UntrustedSvg);
        }
        self.figures += 1;
        self.blocks.push(format!(
            "<figure>\n{t}\n<figcaption><strong>Figure {}.</strong> {}</figcaption></figure>",
            self.figures,
            escape_html(caption)
        ));
        Ok(self)
    }

    /// [`Self::figure_trusted_svg`] for a figure also written beside the page
    /// as `<stem>.svg` and `<stem>.png`: the figure gets the id `fig-<stem>`
    /// and its caption links both files (so every file written is shown, and
    /// every file the page names can be checked to exist).
    pub fn figure_trusted_svg_with_files(
        &mut self,
        svg: &str,
        stem: &str,
        caption: &str,
    ) -> Result<&mut Self, ReportError> {
        self.figure_trusted_svg(svg, caption)?;
        let block = self.blocks.pop().expect("just pushed");
        let stem = escape_html(stem);
        let block = block
            .replacen("<figure>", &format!("<figure id=\"fig-{stem}\">"), 1)
            .replacen(
                "</figcaption></figure>",
                &format!(
                    " <a href=\"{stem}.svg\">SVG</a> · <a href=\"{stem}.png\">PNG</a></figcaption></figure>"
                ),
                1,
            );
        self.blocks.push(block);
        Ok(self)
    }

    /// A numbered figure from an image file (e.g. the PNG next to the page);
    /// `src` (a relative path) and `alt` are escaped.
    pub fn figure_image(&mut self, src: &str, alt: &str, caption: &str) -> &mut Self {
        self.figures += 1;
        self.blocks.push(format!(
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption><strong>Figure {}.</strong> {}</figcaption></figure>",
            escape_html(src),
            escape_html(alt),
            self.figures,
            escape_html(caption)
        ));
        self
    }

    /// Insert markup as is. Only for HTML generated by this crate's own code,
    /// never for text from datasets or users.
    pub fn raw_trusted_html(&mut self, html: &str) -> &mut Self {
        self.blocks.push(html.to_string());
        self
    }

    /// A footer line (provenance: toolkit version, input hashes), escaped.
    pub fn footer(&mut self, text: &str) -> &mut Self {
        self.blocks
            .push(format!("<footer>{}</footer>", escape_html(text)));
        self
    }

    /// The complete page. A table of contents is included when there are at
    /// least two section headings.
    pub fn render(&self) -> String {
        let mut h = String::new();
        h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
        h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
        h.push_str(&format!("<title>{}</title>\n", escape_html(&self.title)));
        h.push_str(&format!("<style>{CSS}</style>\n</head>\n<body>\n"));
        h.push_str(&format!("<h1>{}</h1>\n", escape_html(&self.title)));
        let toc: Vec<_> = self.headings.iter().filter(|(l, _, _)| *l <= 3).collect();
        if toc.iter().filter(|(l, _, _)| *l == 2).count() >= 2 {
            h.push_str("<nav class=\"toc\"><strong>Contents</strong><ul>\n");
            for (level, id, text) in toc {
                h.push_str(&format!(
                    "<li class=\"l{level}\"><a href=\"#{id}\">{}</a></li>\n",
                    escape_html(text)
                ));
            }
            h.push_str("</ul></nav>\n");
        }
        for b in &self.blocks {
            h.push_str(b);
            h.push('\n');
        }
        h.push_str("</body>\n</html>\n");
        h
    }
}
