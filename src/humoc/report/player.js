// humoc report: a stick-figure player on a 2D canvas (perspective projection, orbit by drag).
// Each <div class="player" data-source="ID"> reads the JSON in <script id="ID">:
//   {time: [n], names: [p], frames: [n][3p] (x, y, z in m, z up), edges: [[i, j]],
//    colours: [p] (CSS colours), extra: {names, frames: [n][3q], colour} or null,
//    view: {yaw, pitch, distance} (optional; rad, rad, m)}
// The current frame index is written to the player's data-frame attribute and to its
// ".frame-index" element, the frames played so far to data-played, so a test can see that
// playback advances.
(function () {
  "use strict";

  function Player(root, data) {
    this.root = root;
    this.data = data;
    this.canvas = root.querySelector("canvas");
    this.context = this.canvas.getContext("2d");
    this.slider = root.querySelector("input[type=range]");
    this.button = root.querySelector("button");
    this.label = root.querySelector(".frame-time");
    this.indexLabel = root.querySelector(".frame-index");
    this.frame = 0;
    this.played = 0;  // frames advanced by playback in total (monotonic, unlike the index)
    this.playing = true;
    var view = data.view || {};
    this.yaw = view.yaw !== undefined ? view.yaw : -1.1;
    this.pitch = view.pitch !== undefined ? view.pitch : 0.2;
    this.distance = view.distance !== undefined ? view.distance : 4.0;
    this.slider.max = String(data.time.length - 1);
    var t = data.time;
    this.step_s = t.length > 1 ? (t[t.length - 1] - t[0]) / (t.length - 1) : 0.04;
    this.bind();
    this.draw();
    var self = this;
    this.timer = window.setInterval(function () { self.tick(); }, 40);
  }

  Player.prototype.bind = function () {
    var self = this;
    this.button.addEventListener("click", function () {
      self.playing = !self.playing;
      self.button.textContent = self.playing ? "Pause" : "Play";
    });
    this.slider.addEventListener("input", function () {
      self.frame = parseInt(self.slider.value, 10);
      self.draw();
    });
    var dragging = false, lastX = 0, lastY = 0;
    this.canvas.addEventListener("mousedown", function (e) {
      dragging = true; lastX = e.clientX; lastY = e.clientY;
    });
    window.addEventListener("mouseup", function () { dragging = false; });
    window.addEventListener("mousemove", function (e) {
      if (!dragging) { return; }
      self.yaw -= (e.clientX - lastX) * 0.01;
      self.pitch = Math.max(-1.4, Math.min(1.4, self.pitch + (e.clientY - lastY) * 0.01));
      lastX = e.clientX; lastY = e.clientY;
      self.draw();
    });
    this.canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      self.distance = Math.max(1.0, Math.min(20.0, self.distance * (e.deltaY > 0 ? 1.1 : 0.9)));
      self.draw();
    }, { passive: false });
  };

  Player.prototype.tick = function () {
    if (!this.playing) { return; }
    // advance by real time: 40 ms of the clock per tick
    var advance = Math.max(1, Math.round(0.04 / this.step_s));
    this.frame = (this.frame + advance) % this.data.time.length;
    this.played += advance;
    this.slider.value = String(this.frame);
    this.draw();
  };

  Player.prototype.target = function (values) {
    var sum = [0, 0, 0], count = 0;
    for (var i = 0; i + 2 < values.length; i += 3) {
      if (values[i] === null || isNaN(values[i])) { continue; }
      sum[0] += values[i]; sum[1] += values[i + 1]; sum[2] += values[i + 2]; count += 1;
    }
    return count ? [sum[0] / count, sum[1] / count, sum[2] / count] : [0, 0, 0];
  };

  // Camera looking at the target from yaw/pitch at the given distance; returns a projector.
  Player.prototype.projector = function (target) {
    var w = this.canvas.width, h = this.canvas.height;
    var cy = Math.cos(this.yaw), sy = Math.sin(this.yaw);
    var cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    var eye = [target[0] + this.distance * cp * cy, target[1] + this.distance * cp * sy,
      target[2] + this.distance * sp];
    var forward = [target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]];
    var norm = Math.hypot(forward[0], forward[1], forward[2]);
    forward = [forward[0] / norm, forward[1] / norm, forward[2] / norm];
    var right = [forward[1], -forward[0], 0];
    var rn = Math.hypot(right[0], right[1]) || 1;
    right = [right[0] / rn, right[1] / rn, 0];
    var up = [right[1] * forward[2] - right[2] * forward[1],
      right[2] * forward[0] - right[0] * forward[2],
      right[0] * forward[1] - right[1] * forward[0]];
    var focal = 1.6 * Math.min(w, h);
    return function (p) {
      var d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
      var z = d[0] * forward[0] + d[1] * forward[1] + d[2] * forward[2];
      if (z < 0.05) { return null; }
      var x = d[0] * right[0] + d[1] * right[1] + d[2] * right[2];
      var y = d[0] * up[0] + d[1] * up[1] + d[2] * up[2];
      return [w / 2 + focal * x / z, h / 2 - focal * y / z];
    };
  };

  Player.prototype.point = function (values, i) {
    var x = values[3 * i];
    if (x === null || isNaN(x)) { return null; }
    return [x, values[3 * i + 1], values[3 * i + 2]];
  };

  Player.prototype.draw = function () {
    var ctx = this.context, data = this.data, k = this.frame;
    var values = data.frames[k];
    var target = this.target(values);
    var project = this.projector(target);
    ctx.fillStyle = "#fbfbfd";
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    // floor grid, 0.5 m spacing, around the subject
    ctx.strokeStyle = "#dde";
    ctx.lineWidth = 1;
    var gx = Math.round(target[0] * 2) / 2, gy = Math.round(target[1] * 2) / 2;
    for (var g = -3; g <= 3; g += 0.5) {
      this.segment(project, [gx + g, gy - 3, 0], [gx + g, gy + 3, 0]);
      this.segment(project, [gx - 3, gy + g, 0], [gx + 3, gy + g, 0]);
    }
    ctx.lineWidth = 3;
    for (var e = 0; e < data.edges.length; e++) {
      var a = this.point(values, data.edges[e][0]), b = this.point(values, data.edges[e][1]);
      if (a && b) {
        ctx.strokeStyle = data.colours[data.edges[e][1]] || "#345";
        this.segment(project, a, b);
      }
    }
    for (var i = 0; i < data.names.length; i++) {
      this.dot(project, this.point(values, i), data.colours[i] || "#345", 3);
    }
    if (data.extra) {
      var extra = data.extra.frames[k];
      for (var j = 0; j < data.extra.names.length; j++) {
        this.dot(project, this.point(extra, j), data.extra.colour || "#e80", 2);
      }
    }
    this.root.setAttribute("data-frame", String(k));
    this.root.setAttribute("data-played", String(this.played));
    if (this.indexLabel) { this.indexLabel.textContent = String(k); }
    this.label.textContent = "t = " + data.time[k].toFixed(3) + " s";
  };

  Player.prototype.segment = function (project, a, b) {
    var p = project(a), q = project(b);
    if (!p || !q) { return; }
    var ctx = this.context;
    ctx.beginPath();
    ctx.moveTo(p[0], p[1]);
    ctx.lineTo(q[0], q[1]);
    ctx.stroke();
  };

  Player.prototype.dot = function (project, p, colour, radius) {
    if (!p) { return; }
    var s = project(p);
    if (!s) { return; }
    var ctx = this.context;
    ctx.fillStyle = colour;
    ctx.beginPath();
    ctx.arc(s[0], s[1], radius, 0, 2 * Math.PI);
    ctx.fill();
  };

  function start() {
    var roots = document.querySelectorAll(".player");
    for (var i = 0; i < roots.length; i++) {
      var source = document.getElementById(roots[i].getAttribute("data-source"));
      new Player(roots[i], JSON.parse(source.textContent));
    }
    document.body.setAttribute("data-players", String(roots.length));
  }

  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else {
    start();
  }
})();
