"""A seeded lossy MAVLink link for tests: a TCP proxy between a client (the agent) and a
vehicle (xcell-sim) that parses the byte stream into MAVLink frames with pymavlink and,
per frame and direction, drops it with probability `loss`, delays it by a uniform jitter
of up to `jitter_s` (order kept, as on a serial radio), and duplicates it with
probability `dup`. Bytes that are not a whole frame are dropped. `drop_first` names frames
to lose deterministically, once each: a list of predicates on the pymavlink message (e.g.
the first COMMAND_ACK of NAV_TAKEOFF toward the client). The random draws are
seeded per connection and direction, so a run can be replayed."""
import os
import random
import socket
import threading
import time

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from groundstation import free_port  # noqa: E402


class LossyProxy:
    def __init__(self, target_port, loss=0.3, jitter_s=0.1, dup=0.02, seed=1, drop_first=()):
        self.target_port = target_port
        self.drop_first = list(drop_first)
        self.dropped_first = []
        self.loss, self.jitter_s, self.dup = loss, jitter_s, dup
        self.seed = seed
        self.port = free_port()
        self.stats = {"to_vehicle": [0, 0], "to_client": [0, 0]}  # [frames seen, dropped]
        self._stop = False
        self._listen = socket.socket()
        self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listen.bind(("127.0.0.1", self.port))
        self._listen.listen(4)
        self._listen.settimeout(0.2)
        self._threads = [threading.Thread(target=self._accept, daemon=True)]
        self._threads[0].start()

    def _accept(self):
        n = 0
        while not self._stop:
            try:
                client, _ = self._listen.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            vehicle = socket.create_connection(("127.0.0.1", self.target_port))
            for s in (client, vehicle):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            n += 1
            for src, dst, name, k in ((client, vehicle, "to_vehicle", 1), (vehicle, client, "to_client", 2)):
                rng = random.Random(self.seed * 1000 + n * 10 + k)
                t = threading.Thread(target=self._pump, args=(src, dst, name, rng), daemon=True)
                t.start()
                self._threads.append(t)

    def _pump(self, src, dst, name, rng):
        parser = mavlink2.MAVLink(None)
        parser.robust_parsing = True
        queue, cond = [], threading.Condition()
        last_due = [0.0]

        def sender():
            while not self._stop:
                with cond:
                    while not queue and not self._stop:
                        cond.wait(0.1)
                    if self._stop:
                        return
                    due, data = queue[0]
                now = time.monotonic()
                if due > now:
                    time.sleep(min(due - now, 0.05))
                    continue
                with cond:
                    queue.pop(0)
                try:
                    dst.sendall(data)
                except OSError:
                    return

        threading.Thread(target=sender, daemon=True).start()
        src.settimeout(0.2)
        while not self._stop:
            try:
                chunk = src.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                break
            if not chunk:
                break
            try:
                msgs = parser.parse_buffer(chunk) or []
            except Exception:  # noqa: BLE001 - a garbled frame is passed as bytes below
                msgs = []
            for m in msgs:
                if not hasattr(m, "get_msgbuf"):
                    continue
                frame = m.get_msgbuf()
                self.stats[name][0] += 1
                hit = next((p for p in self.drop_first if p(name, m)), None)
                if hit is not None:
                    self.drop_first.remove(hit)
                    self.dropped_first.append(m.get_type())
                    continue
                if rng.random() < self.loss:
                    self.stats[name][1] += 1
                    continue
                copies = 2 if rng.random() < self.dup else 1
                due = max(last_due[0], time.monotonic() + rng.uniform(0.0, self.jitter_s))
                last_due[0] = due
                with cond:
                    for _ in range(copies):
                        queue.append((due, bytes(frame)))
                    cond.notify()
        for s in (src, dst):
            try:
                s.close()
            except OSError:
                pass

    def close(self):
        self._stop = True
        try:
            self._listen.close()
        except OSError:
            pass
