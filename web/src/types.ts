export interface LiveMarker {
  id: number;
  p: [number, number, number];
  n_cameras: number;
  residual_px: number;
  predicted: boolean;
}

export interface LiveFrame {
  type: "frame";
  sequence: number;
  time_s: number;
  out_wall_ns: number;
  sent_wall_ns: number;
  markers: LiveMarker[];
}

export interface RigCamera {
  id: number;
  width: number;
  height: number;
  model: string;
  params: Record<string, number>;
  center_in_world: [number, number, number];
  corner_rays_in_world: [number, number, number][];
}

export interface Rig {
  units: string;
  cameras: RigCamera[];
}
