// Work estimates from the server (POST /v1/estimates/simulation and /v1/estimates/campaign): the members as
// the service expands them, the engines' work and core-seconds, and whether the service would accept it.
// The pages show these; they never re-derive the estimate themselves.

import { api, num } from "./common.js";

/** One line of text for an estimate answer. */
export function estimateText(estimate) {
  const e = estimate;
  const parts = [`${e.members} member${e.members === 1 ? "" : "s"}`];
  if (e.node_steps != null) parts.push(`${num(e.node_steps, 3)} node-steps`);
  if (e.core_seconds != null) parts.push(`at most about ${num(e.core_seconds, 2)} core-seconds`);
  let text = parts.join(", ");
  if (!e.within_limits) {
    text += ` — beyond this service's limits: ${e.problems.map((p) => `${p.field}: ${p.message}`).join("; ")}`;
  }
  return text;
}

/**
 * A function `estimate(body)` that asks the server for the estimate of `body` at `path` (`simulation` or
 * `campaign`) after `delay` ms without a newer call, and shows the answer in `target`: its text, and the
 * figures in data attributes (data-members, data-node-steps, data-core-seconds, data-within-limits). Only
 * the latest call's answer is shown.
 */
export function serverEstimate(kind, target, delay = 250) {
  let timer = null;
  let controller = null;
  let latest = 0;
  return (body) => {
    clearTimeout(timer);
    timer = setTimeout(async () => {
      controller?.abort();
      controller = new AbortController();
      const mine = ++latest;
      target.dataset.pending = "1";
      try {
        const { data } = await api(`/v1/estimates/${kind}`, { method: "POST", body, signal: controller.signal });
        if (mine !== latest) return;
        target.textContent = estimateText(data);
        target.classList.toggle("beyond", !data.within_limits);
        Object.assign(target.dataset, {
          members: String(data.members), nodeSteps: String(data.node_steps ?? ""),
          coreSeconds: String(data.core_seconds ?? ""), withinLimits: String(data.within_limits),
        });
      } catch (error) {
        if (error.name === "AbortError" || mine !== latest) return;
        target.textContent = `no estimate: ${error.message}`;
        target.classList.add("beyond");
        for (const key of ["members", "nodeSteps", "coreSeconds", "withinLimits"]) delete target.dataset[key];
      } finally {
        if (mine === latest) delete target.dataset.pending;
      }
    }, delay);
  };
}
