// The "line" view: values over a one-dimensional state (a gambler's capital, ...).
// Adds itself to window.RLC_VIEWS; lab.js draws it when a run's env says view "line".
"use strict";
(function () {
  window.RLC_VIEWS = window.RLC_VIEWS || {};
})();
