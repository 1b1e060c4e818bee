// common.inc -- shared helpers for the IFS morph styles (POV-Ray 3.7).
//
// Expects the frame file to have declared BoundsMin / BoundsMax (the union
// of all frames' bounding boxes, fixed for the whole movie).  Everything here
// depends only on those numbers and on image_width / image_height, so the
// framing never changes from frame to frame.
//
// 3-D and orbiting films.  A frame file may also declare Dimension (3 for a
// 3-D attractor), CameraOrbit (the degrees the camera turns over the whole
// film, declared only when not 0) and CameraAngle (this frame's turn); a
// style may declare CameraElevation (degrees the camera is raised above the
// horizontal, looking down at the centre; for a 3-D attractor or an orbiting
// camera only).  The camera then stands
// at IFS_CameraDistance from IFS_Center, turned by CameraAngle about the
// vertical axis (y) through it, and the distance is the least that fits, with
// the margin, every corner of a box that holds the bounds at every angle of
// the orbit (the bounds' own box when the camera does not orbit).  A 2-D film
// whose camera does not orbit is framed exactly as before.
//
// Provides:
//   IFS_Center, IFS_Size, IFS_Extent     bounds centre, size, largest side
//   IFS_Camera(Margin)                   camera on -z looking along +z (or turned
//                                        and raised: see "3-D and orbiting films")
//   IFS_CameraDistance(Margin)           distance camera -> bounds centre
//   IFS_CameraLocation(Margin)           camera position
//   IFS_Turned(V)                        V turned with the camera about the vertical
//   IFS_Solid                            1 for a 3-D attractor (Dimension 3)
//   IFS_Turning                          1 for a 3-D attractor or an orbiting camera
//   IFS_Reach                            furthest horizontal distance of the bounds
//                                        from the vertical axis through IFS_Center
//   IFS_PixelSize(Margin)                world size of a pixel at the centre
//   IFS_VisibleRadius(R, Margin, MinPx)  R, at least MinPx pixels
//   IFS_HSV(H, S, V)                     hsv (H in 0..1) -> rgb
//   IFS_PieceColor(K, N)                 distinct palette colour for piece K of N
//   IFS_GreenColor(K, N)                 crown greens, slightly different hues
//   IFS_AutumnColor(K, N)                greens -> yellow -> orange -> red
//   IFS_BarkColor                        bark brown
//   IFS_Lin(C)                           display (sRGB) value -> linear

#ifndef (IFS_COMMON_INC)
#declare IFS_COMMON_INC = 1;

#ifndef (BoundsMin) #declare BoundsMin = <-1, -1, -1>; #end
#ifndef (BoundsMax) #declare BoundsMax = < 1,  1,  1>; #end

// ---------------------------------------------------------------- bounds ---
#declare IFS_Lo = <min(BoundsMin.x, BoundsMax.x), min(BoundsMin.y, BoundsMax.y), min(BoundsMin.z, BoundsMax.z)>;
#declare IFS_Hi = <max(BoundsMin.x, BoundsMax.x), max(BoundsMin.y, BoundsMax.y), max(BoundsMin.z, BoundsMax.z)>;
#declare IFS_Center = (IFS_Lo + IFS_Hi) / 2;
#declare IFS_Size   = IFS_Hi - IFS_Lo;
#declare IFS_Extent = max(IFS_Size.x, IFS_Size.y, IFS_Size.z, 1e-6);
// Guard against a flat box (a single point or a line): give every side at
// least a small fraction of the largest side so the framing stays sane.
#declare IFS_Size = <max(IFS_Size.x, 0.02 * IFS_Extent),
                     max(IFS_Size.y, 0.02 * IFS_Extent),
                     max(IFS_Size.z, 0)>;

#declare IFS_Aspect = image_width / image_height;

// Vertical field of view of every style (degrees).  A moderate angle keeps
// the perspective gentle while still giving 3-D attractors some depth.
#ifndef (IFS_VFov) #declare IFS_VFov = 30; #end

// A 3-D attractor or an orbiting camera: the framing below allows for depth
// and turning.  A flat film with a fixed camera keeps the original framing.
#ifdef (Dimension)
  #declare IFS_Solid = (Dimension >= 3);
#else
  #declare IFS_Solid = 0;
#end
#ifdef (CameraOrbit)
  #declare IFS_Turning = 1;
#else
  #declare IFS_Turning = IFS_Solid;
#end
#ifndef (CameraAngle) #declare CameraAngle = 0; #end

// The camera's elevation (degrees; a style declares CameraElevation before it
// places the camera), 0 unless the framing is turning.
#macro IFS_Elevation()
  #ifdef (CameraElevation)
    #local E = CameraElevation * IFS_Turning;
  #else
    #local E = 0;
  #end
  (E)
#end

// The bounds' largest horizontal distance from the vertical axis through the
// centre: half the box's horizontal diagonal, a radius that holds the
// attractor at every angle of the camera's turn.
#declare IFS_Reach = 0.5 * vlength(<IFS_Size.x, 0, IFS_Size.z>);

// Half the sides of the box the camera must fit, about IFS_Center, in the
// camera's turned frame: an orbiting camera fits the upright square prism of
// half side IFS_Reach (it holds the bounds at every angle), a fixed one the
// bounds themselves.
#ifdef (CameraOrbit)
  #declare IFS_FitHalf = <IFS_Reach, IFS_Size.y / 2, IFS_Reach>;
#else
  #declare IFS_FitHalf = IFS_Size / 2;
#end

// Distance from the camera to the bounds centre so that the whole bounds box
// (its near face, which is the largest on screen) fits inside the image with
// Margin (e.g. 0.08 = 8 %) left free on every side, for any aspect ratio.
//
// Turning: the least distance at which every corner Q (about the centre) of
// the fitted box projects inside the image with the margin.  With the view
// direction F, screen right R and up U of a camera raised by E degrees, a
// corner lies at depth D + Q.F and needs |Q.R| <= Fill TanH (D + Q.F) and
// |Q.U| <= Fill TanV (D + Q.F).  With E = 0 and the bounds' own box this is
// the formula of a fixed camera.
#macro IFS_CameraDistance(Margin)
  #local TanV = tan(radians(IFS_VFov / 2));
  #local TanH = TanV * IFS_Aspect;
  #local Fill = max(1 - 2 * Margin, 0.05);
  #if (IFS_Turning)
    #local Up = radians(IFS_Elevation());
    #local F = <0, -sin(Up), cos(Up)>;
    #local U = <0, cos(Up), sin(Up)>;
    #local D = 0;
    #local I = 0;
    #while (I < 8)
      #local Q = IFS_FitHalf * <2 * mod(I, 2) - 1, 2 * mod(div(I, 2), 2) - 1, 2 * div(I, 4) - 1>;
      #local D = max(D, abs(Q.x) / (Fill * TanH) - vdot(Q, F),
                        abs(vdot(Q, U)) / (Fill * TanV) - vdot(Q, F));
      #local I = I + 1;
    #end
  #else
    #local DFront = max(IFS_Size.x / 2 / (Fill * TanH), IFS_Size.y / 2 / (Fill * TanV));
    #local D = DFront + IFS_Size.z / 2;
  #end
  (D)
#end

// V turned with the camera about the vertical axis (for the lights, which
// keep their place relative to the viewer, and a backdrop that stays behind
// the attractor): unchanged when the camera does not orbit.
#macro IFS_Turned(V)
  #ifdef (CameraOrbit)
    #local W = vrotate(V, -y * CameraAngle);
  #else
    #local W = V;
  #end
  (W)
#end

// Camera on the -z side of the bounds, looking along +z at the centre;
// y is up and x is to the right (the IFS's own x, y).  Turning: raised by
// CameraElevation degrees and turned by CameraAngle about the vertical axis
// (positive angles move the camera to its right, towards +x at first).
#macro IFS_Camera(Margin)
  #local D = IFS_CameraDistance(Margin);
  #local HFov = 2 * degrees(atan(tan(radians(IFS_VFov / 2)) * IFS_Aspect));
  #if (IFS_Turning)
  camera {
    perspective
    location IFS_CameraLocation(Margin)
    direction z
    up y
    right x * IFS_Aspect
    angle HFov
    look_at IFS_Center
  }
  #else
  camera {
    perspective
    location IFS_Center - z * D
    direction z
    up y
    right x * IFS_Aspect
    angle HFov
    look_at IFS_Center
  }
  #end
#end

// World size of one pixel on the plane through the bounds centre, as seen by
// IFS_Camera(Margin).
#macro IFS_PixelSize(Margin)
  (2 * IFS_CameraDistance(Margin) * tan(radians(IFS_VFov / 2)) / image_height)
#end

// Sphere radius to use for the points: the given radius, but never less than
// MinPixels pixels on screen.  A row of spheres thinner than about one pixel
// can fall between the pixel centres and vanish (e.g. a straight trunk that
// lies exactly on the image's centre line), and low resolutions would lose
// the shape; redeclaring PointRadius with this before the data file is
// included keeps every piece visible at every resolution.
#macro IFS_VisibleRadius(R, Margin, MinPixels)
  max(R, MinPixels * IFS_PixelSize(Margin))
#end

// Camera position of IFS_Camera (for placing lights relative to the viewer).
#macro IFS_CameraLocation(Margin)
  #if (IFS_Turning)
    #local L = IFS_Center + IFS_Turned(vrotate(-z * IFS_CameraDistance(Margin), x * IFS_Elevation()));
  #else
    #local L = IFS_Center - z * IFS_CameraDistance(Margin);
  #end
  (L)
#end

// --------------------------------------------------------------- colours ---
// All palettes below are written as display (sRGB) values; the colour macros
// return linear values for scenes that use assumed_gamma 1.0.
#macro IFS_Lin(C)
  #local CC = <max(C.x, 0), max(C.y, 0), max(C.z, 0)>;
  (<pow(CC.x, 2.2), pow(CC.y, 2.2), pow(CC.z, 2.2)>)
#end

// hsv -> rgb, H in 0..1 (wraps), S and V in 0..1.
#macro IFS_HSV(H, S, V)
  #local HH = (H - floor(H)) * 6;
  #local I = floor(HH);
  #local F = HH - I;
  #local P = V * (1 - S);
  #local Q = V * (1 - S * F);
  #local T = V * (1 - S * (1 - F));
  #switch (I)
    #case (0) #local C = <V, T, P>; #break
    #case (1) #local C = <Q, V, P>; #break
    #case (2) #local C = <P, V, T>; #break
    #case (3) #local C = <P, Q, V>; #break
    #case (4) #local C = <T, P, V>; #break
    #else     #local C = <V, P, Q>;
  #end
  (C)
#end

// Distinct, pleasant colours for up to 8 pieces; beyond that the hue keeps
// stepping by the golden angle so neighbours stay distinguishable.
#declare IFS_Palette = array[8] {
  <0.90, 0.36, 0.28>,   // coral red
  <0.20, 0.55, 0.85>,   // sky blue
  <0.96, 0.72, 0.22>,   // saffron
  <0.30, 0.72, 0.45>,   // jade green
  <0.62, 0.40, 0.82>,   // lavender
  <0.18, 0.74, 0.76>,   // teal
  <0.94, 0.50, 0.62>,   // rose
  <0.62, 0.76, 0.28>    // lime
}

#macro IFS_PieceColor(K, N)
  #local KK = mod(max(floor(K), 0), 1000);
  #if (KK < 8)
    #local C = IFS_Palette[KK];
  #else
    #local C = IFS_HSV(0.03 + KK * 0.381966, 0.62, 0.88);
  #end
  IFS_Lin(C)
#end

// Crown greens: hue stays in the yellow-green .. blue-green band, value and
// saturation vary a little, so pieces read as one crown of several tones.
#macro IFS_GreenColor(K, N)
  #local KK = max(floor(K), 0);
  #local T = mod(KK * 0.618034, 1);
  #local C = IFS_HSV(0.21 + 0.11 * T, 0.78 + 0.10 * mod(KK, 2), 0.56 + 0.14 * mod(KK * 0.381966, 1));
  IFS_Lin(C)
#end

// Autumn crown: greens, olive, gold, orange, rust.
#declare IFS_Autumn = array[6] {
  <0.33, 0.52, 0.16>,
  <0.80, 0.58, 0.12>,
  <0.74, 0.30, 0.08>,
  <0.52, 0.55, 0.14>,
  <0.86, 0.44, 0.10>,
  <0.58, 0.17, 0.07>
}
#macro IFS_AutumnColor(K, N)
  #local C = IFS_Autumn[mod(max(floor(K), 0), 6)];
  IFS_Lin(C)
#end

#declare IFS_BarkColor = IFS_Lin(<0.46, 0.29, 0.16>);

#end // IFS_COMMON_INC
