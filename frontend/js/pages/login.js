// Sign in: e-mail and password -> POST /api/v1/auth/login (cookies vm_session, vm_csrf).

import { h, clear, errorBox } from "../dom.js";
import { login, session, signedIn } from "../session.js";
import { renderWho } from "../app.js";

export function render(view, _params, query) {
  const next = query.get("next") || "#/";
  const message = h("div", { "aria-live": "assertive" });
  const email = h("input", { type: "email", name: "email", autocomplete: "username", required: true, id: "login-email" });
  const password = h("input", { type: "password", name: "password", autocomplete: "current-password", required: true, id: "login-password" });
  const submit = h("button", { class: "primary", type: "submit" }, "Sign in");
  const form = h("form", { class: "stack panel", onsubmit: async (e) => {
    e.preventDefault();
    submit.disabled = true;
    clear(message);
    try {
      await login(email.value.trim(), password.value);
      renderWho();
      location.hash = next.startsWith("#/login") ? "#/" : next;
    } catch (err) {
      clear(message, errorBox(err, "Not signed in"));
      password.select();
    } finally {
      submit.disabled = false;
    }
  } },
  h("label", { for: "login-email" }, "E-mail", email),
  h("label", { for: "login-password" }, "Password", password),
  h("div", { class: "row" }, submit,
    session() && !signedIn() ? h("a", { href: next.startsWith("#/login") ? "#/" : next }, `Continue as guest (${session().role})`) : null),
  message);
  view.append(h("h1", {}, "Sign in"),
    h("p", { class: "muted" }, "Operators acknowledge alarms; administrators also set up berths, cameras, vessels, criteria, webhooks and users."),
    form);
  email.focus();
}
