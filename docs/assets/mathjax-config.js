// MathJax 2.7: jupyter-server-mathjax's copy (its one combined configuration, HTML-CSS output with the STIX-Web
// fonts it ships), served by the site itself. It typesets what pymdownx.arithmatex marks: \( \) inline, \[ \]
// display. Its blank fallback font is url(about:blank) by default, which Chromium reports as a console error: a
// local() source instead, never fetched.
window.MathJax = {
  tex2jax: {inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]], ignoreClass: ".*", processClass: "arithmatex"},
  TeX: {extensions: ["AMSmath.js", "AMSsymbols.js"]},
  "HTML-CSS": {
    availableFonts: ["STIX-Web"], preferredFont: "STIX-Web", webFont: "STIX-Web", imageFont: null,
    styles: {"@font-face": {"font-family": "MathJax_Blank", src: "local('MathJax_Blank')"}},
  },
  messageStyle: "none",
  showMathMenu: false,
};
