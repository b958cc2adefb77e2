// Constants the editor's modules share: segment colours and the drawing tools.

export const COLORS = ["#4fc3f7", "#81c784", "#ba68c8", "#ffb74d", "#4db6ac", "#f06292", "#aed581"];
export const TOOLS = {
  select: { key: "v", label: "Select", hint: "click to select, drag points to move" },
  line: { key: "l", label: "Line", hint: "click the start, then each end (chains from the last end)" },
  circle: { key: "c", label: "Circle", hint: "click the centre, then a point on the circle" },
  hover: { key: "h", label: "Hover", hint: "click where to hover" },
  obstacle: { key: "o", label: "Obstacle", hint: "click the centre, then the radius" },
  fence: { key: "g", label: "Geofence", hint: "click corners; click the first one or press Enter to close" },
};
