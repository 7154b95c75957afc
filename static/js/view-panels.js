// The "panels" view: small grids side by side (Blackjack's usable-ace and no-usable-ace
// tables, a car-rental policy per improvement step, ...). Adds itself to window.RLC_VIEWS.
"use strict";
(function () {
  window.RLC_VIEWS = window.RLC_VIEWS || {};
})();
