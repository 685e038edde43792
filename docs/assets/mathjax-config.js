// MathJax 2 (served from the site itself) typesets what pymdownx.arithmatex marks: \( \) inline, \[ \] display.
window.MathJax = {
  tex2jax: {inlineMath: [["\\(", "\\)"]], displayMath: [["\\[", "\\]"]], ignoreClass: ".*", processClass: "arithmatex"},
  TeX: {extensions: ["AMSmath.js", "AMSsymbols.js"]},
  messageStyle: "none",
  showMathMenu: false,
};
