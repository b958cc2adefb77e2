// The editor's server actions (save, load, new, import, export): methods mixed into Editor
// (editor.js), `this` is the editor.

import { api, ApiError } from "./api.js";
import { confirmDialog, download, el, toast } from "./dom.js";
import { emptyMission } from "./editor.js";

export class EditorFiles {
  // --- server actions -------------------------------------------------------------------
  async save() {
    try {
      const out = this.missionId ? await api.putMission(this.missionId, this.mission) : await api.createMission(this.mission);
      this.missionId = out.id;
      this.dirty = false;
      this.problems = [];
      this.renderPanel();
      toast(`saved as ${out.id}`, "ok");
      return out.id;
    } catch (err) {
      if (err instanceof ApiError && err.problems.length) {
        this.problems = err.problems;
        this.validSummary = null;
        this.renderPanel();
        this.map.render();
      }
      toast(`save failed: ${err.message}`, "error", 6000);
      return null;
    }
  }

  async refreshMissionList(select) {
    try {
      const list = await api.listMissions();
      select.replaceChildren(
        el("option", { value: "" }, list.length ? "Load a mission…" : "No stored missions"),
        ...list.map((m) => el("option", { value: m.id }, `${m.name} (${m.id}, ${m.segments} seg)`)),
      );
    } catch (err) {
      toast(`missions: ${err.message}`, "error");
    }
  }

  async open(id) {
    if (this.dirty && !(await confirmDialog("Discard unsaved changes?", { okText: "Discard" }))) return;
    const out = await api.getMission(id);
    this.load(out.mission, out.id);
    toast(`loaded ${out.id}`, "ok");
  }

  async newMission() {
    if (this.dirty && !(await confirmDialog("Discard unsaved changes?", { okText: "Discard" }))) return;
    this.load(emptyMission());
  }

  async importFile(file, usePlanSpeeds) {
    let doc;
    try {
      doc = JSON.parse(await file.text());
    } catch {
      toast(`${file.name}: not a JSON file`, "error");
      return;
    }
    const base = file.name.replace(/\.(plan|json)$/i, "");
    try {
      const res = await api.importFile(doc, { use_plan_speeds: usePlanSpeeds, name: doc.fileType === "Plan" ? base : undefined });
      this.load(res.mission, null);
      this.dirty = true;
      this.renderPanel();
      const notes = res.notes?.length ? ` (${res.notes.length} note${res.notes.length > 1 ? "s" : ""}: ${res.notes.join("; ")})` : "";
      toast(`imported ${file.name} as ${res.format}${notes}`, "ok", 8000);
    } catch (err) {
      toast(`import ${file.name}: ${err.message}`, "error", 10000);
    }
  }

  async exportAs(format) {
    if (!this.missionId || this.dirty) {
      const id = await this.save();
      if (!id) return;
    }
    try {
      const { text } = await api.exportText(this.missionId, format);
      download(`${this.missionId}.${format === "plan" ? "plan" : "json"}`, text);
    } catch (err) {
      toast(`export: ${err.message}`, "error", 8000);
    }
  }
}
