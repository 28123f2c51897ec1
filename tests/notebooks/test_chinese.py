"""A Chinese path through the course: every task statement, written question and lecture section has
Chinese text, every lecture ends with a Chinese 小结, and the glossary covers the terms they use."""

from __future__ import annotations

import re
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
LECTURES = sorted(ROOT.glob("lectures/*.ipynb"))
ASSIGNMENTS = sorted([*ROOT.glob("solutions/*/*.ipynb"), *ROOT.glob("exercises/*/*.ipynb")])
ids = lambda paths: [str(p.relative_to(ROOT)) for p in paths]  # noqa: E731

# A Chinese sentence, not a bilingual heading or a stray term: 15 CJK characters in a row
# (full-width punctuation counts, since it only occurs inside Chinese text).
CJK_RUN = re.compile(r"[\u4e00-\u9fff\u3000-\u303f\uff00-\uffef]{15,}")
PROMPT = re.compile(r"\d+-t\d+[a-z]?-(prompt|question)(-[a-z0-9]+)?$")
WRITTEN = re.compile(r"(\d+-t\d+[a-z]?)-written$")


def _body(source):
    """The text of a cell without its heading lines."""
    return "\n".join(line for line in source.splitlines() if not line.lstrip().startswith("#"))


_SYMBOLS = re.compile(r"\s*(\$\$.*?\$\$|\$[^$\n]*\$|`[^`\n]*`)\s*", re.S)


def _has_chinese(text):
    """A Chinese sentence, in which formulas and code names are neutral (they carry no language)."""
    return bool(CJK_RUN.search(_SYMBOLS.sub("", text)))


def test_the_pattern_tells_chinese_from_headings():
    assert _has_chinese("用你的 `h_a` 为 9 参数模型编写代价函数，返回模长残差的平方和。")
    assert not _has_chinese("## 任务 1：误差模型 · Task 1: the error model")
    assert not _has_chinese("书面回答 · Written answer (2 points). Compare the two errors.")
    assert not _has_chinese(_body("## 任务六：为什么用两个质量块呢这是一个标题 · Task 6\n\nEnglish only."))
    assert _has_chinese("`cost_plus` 与 `cost_minus` 有什么关系？这说明用模长拟合 $\\Delta\\psi_a$ 时会遇到什么问题？")
    assert not _has_chinese("书面回答 $x$ 中文 `y` 可以 $z$ 英文")


def test_there_are_tasks_and_lectures():
    assert len(LECTURES) == 10
    assert any("solutions" in str(p) for p in ASSIGNMENTS) or not (ROOT / "solutions").exists()
    assert any("exercises" in str(p) for p in ASSIGNMENTS)


@pytest.mark.parametrize("path", ASSIGNMENTS, ids=ids(ASSIGNMENTS))
def test_every_task_prompt_and_question_has_a_chinese_statement(path):
    nb = nbformat.read(path, as_version=4)
    prompts = [c for c in nb.cells if c.cell_type == "markdown" and PROMPT.match(c.id or "")]
    assert prompts, f"{path.name}: no task prompts found"
    english_only = [c.id for c in prompts if not _has_chinese(_body(c.source))]
    assert not english_only, (f"{path.name}: these prompts have no Chinese statement beyond the "
                              f"heading (put one before the English): {english_only}")
    # Chinese first, then English: the first Chinese sentence comes before the first English one.
    late = []
    for c in prompts:
        body = re.sub(r"\*\*[^*]*\*\*|<[^>]*>", "", _SYMBOLS.sub("", _body(c.source)))
        zh, en = CJK_RUN.search(body), re.search(r"[A-Za-z]+(\s+[A-Za-z]+){4,}", body)
        if en and en.start() < zh.start():
            late.append(c.id)
    assert not late, f"{path.name}: the Chinese statement should come before the English: {late}"


@pytest.mark.parametrize("path", ASSIGNMENTS, ids=ids(ASSIGNMENTS))
def test_every_written_answer_has_a_chinese_question(path):
    """The locked markdown cell right above a hand-graded answer asks in Chinese too."""
    nb = nbformat.read(path, as_version=4)
    missing = []
    for i, c in enumerate(nb.cells):
        m = WRITTEN.match(c.id or "") if "written" in (c.id or "") else None
        if not (m and c.metadata.get("nbgrader", {}).get("grade")):
            continue
        task = m.group(1)
        above = [d for d in nb.cells[:i] if d.cell_type == "markdown" and (d.id or "").startswith(task)
                 and not (d.id or "").endswith("-written")]
        if not above or not _has_chinese(_body(above[-1].source)):
            missing.append(c.id)
    assert not missing, f"{path.name}: written answers without a Chinese question above them: {missing}"


@pytest.mark.parametrize("path", ASSIGNMENTS, ids=ids(ASSIGNMENTS))
def test_the_introduction_accepts_answers_in_chinese(path):
    nb = nbformat.read(path, as_version=4)
    intro = next(c for c in nb.cells if c.cell_type == "markdown")
    assert re.search(r"中文[^。\n]*(作答|回答|均可|可以)|可以用中文|用中文或英文", intro.source), (
        f"{path.name}: the introduction should say that answers in Chinese are accepted")


def _sections(nb):
    """(heading, text until the next `##` heading) for every `##` heading of a notebook."""
    lines = [line for c in nb.cells if c.cell_type == "markdown" for line in [*c.source.splitlines(), ""]]
    out, head, buf = [], None, []
    for line in lines:
        if line.startswith("## "):
            if head is not None:
                out.append((head, "\n".join(buf)))
            head, buf = line, []
        elif head is not None:
            buf.append(line)
    if head is not None:
        out.append((head, "\n".join(buf)))
    return out


@pytest.mark.parametrize("path", LECTURES, ids=ids(LECTURES))
def test_every_lecture_section_has_chinese_text(path):
    sections = _sections(nbformat.read(path, as_version=4))
    assert sections, f"{path.name} has no ## sections"
    english_only = [h for h, text in sections if not _has_chinese(_body(text))]
    assert not english_only, f"{path.name}: sections without a Chinese paragraph: {english_only}"


@pytest.mark.parametrize("path", LECTURES, ids=ids(LECTURES))
def test_every_lecture_has_a_chinese_summary(path):
    sections = _sections(nbformat.read(path, as_version=4))
    summary = [text for h, text in sections if h.startswith("## 小结")]
    assert summary, f"{path.name}: no `## 小结 · Summary` section"
    assert _has_chinese(_body(summary[-1])), f"{path.name}: the 小结 has no Chinese paragraph"


# Terms of the Chinese paragraphs that a student may need to look up; each must be in the glossary.
TERMS = [t.replace("_", " ") for t in """比力 质量块 误差模型 测量模型 自动校正 一般校正 安装误差 比例因子 零偏 漂移 高斯白噪声 随机游走
雅可比矩阵 可观测 三角模型 克拉美-罗界 蒙特卡罗 六面校准 静止区间 阿伦方差 杆臂 饱和 俯仰角 滚转角 偏航角
科里奥利力 四元数 龙格–库塔 角度随机游走 零偏不稳定性 角速率随机游走 驱动轴 检测轴 g_敏感度 磁阻效应 洛伦兹力
硬铁 软铁 椭球拟合 覆盖度 拟合度 世界地磁模型 磁航向 真航向 磁偏角 倾斜补偿 杂散回波 波束锥角 盲区 有效性滤波
国际标准大气 静压 动压 下洗 卡尔曼滤波 在线校正 因果 飞行时间 激光扫描测距雷达 扫描平面 点云 一致性 分裂–合并
总体最小二乘 视场 通道 伪距 钟差 高斯–牛顿法 精度因子 截止高度角 电离层 对流层 广播星历 精密星历 单点定位 差分GPS
基准站 流动站 伪距改正数 多径 载波相位 整周模糊度 双差 系统间偏差 北斗 针孔模型 中心摄影 透视投影 焦距 归一化焦距
像元尺寸 主点 内参 外参 内参矩阵 径向畸变 切向畸变 单应矩阵 张正友标定法 重投影误差 棋盘格 标定板 亚像素 机器视觉
地球表面惯性坐标系 摄像机坐标系 图像坐标系 机体坐标系 当地东北天坐标系 代价函数 残差 均方根 最小二乘 温度补偿 预热
加热器 外部参数标定 历元 簇长 Hamilton_乘积 奇异值分解 右奇异向量 归一化_DLT""".split()]


def _markdown(paths):
    return "\n".join(c.source for p in paths for c in nbformat.read(p, as_version=4).cells
                     if c.cell_type == "markdown")


def test_the_glossary_covers_the_terms_of_the_chinese_text():
    nb = nbformat.read(ROOT / "lectures" / "00_overview.ipynb", as_version=4)
    glossary = next(c.source for c in nb.cells if "## 术语表" in c.source)
    rows = "\n".join(line.split("|")[1] for line in glossary.splitlines() if line.startswith("| ")
                     and line.count("|") >= 4)
    squeeze = lambda s: re.sub(r"\s+", "", s)  # noqa: E731
    used, rows = squeeze(_markdown([*LECTURES, *ASSIGNMENTS])), squeeze(rows)
    assert sum(squeeze(t) in used for t in TERMS) > len(TERMS) // 2, "the term list is out of date"
    missing = [t for t in TERMS if squeeze(t) in used and squeeze(t) not in rows]
    assert not missing, f"terms of the Chinese text missing from the glossary in lecture 00: {missing}"
    assert "地球表面惯性坐标系" in rows, "use the slides' term for the earth frame"
