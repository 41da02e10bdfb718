"""A self-contained HTML page that shows a triangle mesh in 3D with plain WebGL: no library, no network,
no kernel. Drag to orbit, wheel to zoom, shift-drag to pan."""

from __future__ import annotations

import base64
import html

import numpy as np

_PAGE = """<!doctype html>
<html><head><meta charset="utf-8"><title>__TITLE__</title>
<style>html,body{margin:0;height:100%;background:#f4f4f2;font-family:sans-serif}
#c{width:100%;height:100%;display:block}#t{position:absolute;left:12px;top:8px;color:#333}</style></head>
<body><canvas id="c"></canvas><div id="t">__TITLE__ · __INFO__ · drag: orbit, wheel: zoom, shift-drag: pan</div>
<script>
"use strict";
function dec(s, T){const b=atob(s);const u=new Uint8Array(b.length);for(let i=0;i<b.length;i++)u[i]=b.charCodeAt(i);
return new T(u.buffer);}
const P=dec("__V__",Float32Array), I=dec("__F__",Uint32Array);
const cv=document.getElementById("c"); const gl=cv.getContext("webgl",{antialias:true});
if(!gl){document.getElementById("t").textContent="WebGL is not available in this browser.";}
gl.getExtension("OES_element_index_uint");
const n=P.length/3, N=new Float32Array(P.length);
for(let f=0;f<I.length;f+=3){const a=3*I[f],b=3*I[f+1],c=3*I[f+2];
const ux=P[b]-P[a],uy=P[b+1]-P[a+1],uz=P[b+2]-P[a+2],vx=P[c]-P[a],vy=P[c+1]-P[a+1],vz=P[c+2]-P[a+2];
const nx=uy*vz-uz*vy,ny=uz*vx-ux*vz,nz=ux*vy-uy*vx;for(const k of [a,b,c]){N[k]+=nx;N[k+1]+=ny;N[k+2]+=nz;}}
let lo=[1e30,1e30,1e30],hi=[-1e30,-1e30,-1e30];
for(let i=0;i<n;i++)for(let k=0;k<3;k++){lo[k]=Math.min(lo[k],P[3*i+k]);hi[k]=Math.max(hi[k],P[3*i+k]);}
const ctr=[0,1,2].map(k=>(lo[k]+hi[k])/2), rad=Math.hypot(hi[0]-lo[0],hi[1]-lo[1],hi[2]-lo[2])/2||1;
function sh(t,s){const o=gl.createShader(t);gl.shaderSource(o,s);gl.compileShader(o);return o;}
const pr=gl.createProgram();
gl.attachShader(pr,sh(gl.VERTEX_SHADER,"attribute vec3 p,q;uniform mat4 M;varying vec3 nn;void main(){nn=q;gl_Position=M*vec4(p,1.);}"));
gl.attachShader(pr,sh(gl.FRAGMENT_SHADER,"precision mediump float;varying vec3 nn;uniform mat4 R;void main(){vec3 m=normalize((R*vec4(nn,0.)).xyz);"+
"float d=abs(dot(m,normalize(vec3(.3,.4,1.))));gl_FragColor=vec4(vec3(.25,.45,.75)*(.25+.75*d)+vec3(.15)*pow(d,24.),1.);}"));
gl.linkProgram(pr);gl.useProgram(pr);
function buf(d,t){const b=gl.createBuffer();gl.bindBuffer(t,b);gl.bufferData(t,d,gl.STATIC_DRAW);return b;}
buf(P,gl.ARRAY_BUFFER);const lp=gl.getAttribLocation(pr,"p");gl.enableVertexAttribArray(lp);gl.vertexAttribPointer(lp,3,gl.FLOAT,false,0,0);
buf(N,gl.ARRAY_BUFFER);const lq=gl.getAttribLocation(pr,"q");gl.enableVertexAttribArray(lq);gl.vertexAttribPointer(lq,3,gl.FLOAT,false,0,0);
buf(I,gl.ELEMENT_ARRAY_BUFFER);gl.enable(gl.DEPTH_TEST);
let yaw=-0.6,pitch=0.6,dist=2.4,pan=[0,0];
function mul(a,b){const o=new Float32Array(16);for(let i=0;i<4;i++)for(let j=0;j<4;j++){let s=0;for(let k=0;k<4;k++)s+=a[k*4+j]*b[i*4+k];o[i*4+j]=s;}return o;}
function draw(){const w=cv.clientWidth,h=cv.clientHeight;cv.width=w*devicePixelRatio;cv.height=h*devicePixelRatio;
gl.viewport(0,0,cv.width,cv.height);gl.clearColor(.96,.96,.95,1);gl.clear(gl.COLOR_BUFFER_BIT|gl.DEPTH_BUFFER_BIT);
const cy=Math.cos(yaw),sy=Math.sin(yaw),cp=Math.cos(pitch),sp=Math.sin(pitch);
const Ry=[cy,0,-sy,0, 0,1,0,0, sy,0,cy,0, 0,0,0,1], Rx=[1,0,0,0, 0,cp,sp,0, 0,-sp,cp,0, 0,0,0,1];
const Rz=[1,0,0,0, 0,0,-1,0, 0,1,0,0, 0,0,0,1];
const R=mul(Rx,mul(Ry,Rz));
const S=1/rad, T=[S,0,0,0, 0,S,0,0, 0,0,S,0, -ctr[0]*S,-ctr[1]*S,-ctr[2]*S,1];
const V=[1,0,0,0, 0,1,0,0, 0,0,1,0, pan[0],pan[1],-dist,1];
const f=1/Math.tan(0.45), a=w/h, nr=0.05, fr=50;
const Pm=[f/a,0,0,0, 0,f,0,0, 0,0,(fr+nr)/(nr-fr),-1, 0,0,2*fr*nr/(nr-fr),0];
gl.uniformMatrix4fv(gl.getUniformLocation(pr,"M"),false,mul(Pm,mul(V,mul(R,T))));
gl.uniformMatrix4fv(gl.getUniformLocation(pr,"R"),false,R);
gl.drawElements(gl.TRIANGLES,I.length,gl.UNSIGNED_INT,0);}
let drag=null;cv.onmousedown=e=>{drag=[e.clientX,e.clientY,e.shiftKey];};window.onmouseup=()=>{drag=null;};
window.onmousemove=e=>{if(!drag)return;const dx=e.clientX-drag[0],dy=e.clientY-drag[1];
if(drag[2]){pan[0]+=dx*dist/800;pan[1]-=dy*dist/800;}else{yaw+=dx*0.01;pitch+=dy*0.01;}drag=[e.clientX,e.clientY,drag[2]];draw();};
cv.onwheel=e=>{e.preventDefault();dist*=Math.exp(e.deltaY*0.001);draw();};window.onresize=draw;draw();
</script></body></html>
"""


def mesh_html(V: np.ndarray, F: np.ndarray, title: str = "smocknb preview", info: str = "") -> str:
    """A standalone HTML viewer for the mesh ``(V, F)`` (positions embedded as base64 float32)."""
    v = base64.b64encode(np.ascontiguousarray(V, dtype="<f4").tobytes()).decode("ascii")
    f = base64.b64encode(np.ascontiguousarray(F, dtype="<u4").tobytes()).decode("ascii")
    info = info or f"{len(V)} vertices, {len(F)} triangles"
    return (_PAGE.replace("__TITLE__", html.escape(title)).replace("__INFO__", html.escape(info))
            .replace("__V__", v).replace("__F__", f))
